"""ADAPTER -- a run's record channels, as issue 17 fixes them; the ``diagnose`` branch's record module replaces it.

======================================================================
MERGE NOTE: :func:`record_channels` is the one function the dataset
generator calls to turn a ``cosim.run`` result into a record.  When the
record module of the ``diagnose`` branch (issue 17, ``docs/record.md``,
``hoist-mj simulate --record``) lands, make :func:`record_channels` call it
and delete the body below; the columns (:data:`RECORD_CHANNELS`) are
already that format's.
======================================================================

Channels (SI, one row per control tick, 1 kHz at the default 1 ms period):

=====================  =====  ==================================================================
column                 unit   meaning
=====================  =====  ==================================================================
``time_s``             s      time from the segment's start
``position_m``         m      height of the container's centre of mass up the shaft (the encoder)
``acc_top_m_s2``       m/s^2  container lateral acceleration at the upper shoe level (+x: A to B)
``acc_bottom_m_s2``    m/s^2  the same at the lower shoe level
``stroke_i_m``         m      buffer deflection of shoe i (1, 2 lower on A, B; 3, 4 upper), + compression
``current_i_A``        A      current the damper controller commanded to shoe i's damper
=====================  =====  ==================================================================

Through the config's ``[sensors]`` chain (:mod:`hoist_mj.model.sensors`): the
accelerations are what the accelerometers on the container at shoes 1 (lower
level) and 3 (upper level) read, ``a + bias + acc_noise * n``; the strokes what
the stroke sensors read, ``delta + stroke_noise * n``.  The noise is the very
noise those sensors gave the controller during the run: the same generator
(``default_rng(sensors.seed)``), drawn in the same blocks of nine standard
normals per tick (column 1 + i for the accelerometer at shoe i, 5 + i for its
stroke sensor, i = 0..3), so a logged record and what the controller saw agree.

The true acceleration at a shoe level is the centre-of-mass accelerometer's
reading (the prototype's, exact) plus the pitch contribution, the time
derivative of ``container_v_at_shoe - v_c`` (a central difference at the
control rate, second order; the pitch motion is slow beside 1 kHz, the
sharpest event here, a gap's ~1 ms spike, lives in the lateral part, which
is exact).
"""

from __future__ import annotations

import numpy as np

from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config
from hoist_mj.model.sensors import _BLOCK, N_CHANNELS, SensorParams

#: The record's columns, in the order of issue 17's record format.
RECORD_CHANNELS = ("time_s", "position_m", "acc_top_m_s2", "acc_bottom_m_s2",
                   *(f"stroke_{i}_m" for i in range(1, 5)), *(f"current_{i}_A" for i in range(1, 5)))
#: Channel units (the suffix of each name).
CHANNEL_UNITS = {"time_s": "s", "position_m": "m", "acc_top_m_s2": "m/s^2", "acc_bottom_m_s2": "m/s^2",
                 **{f"stroke_{i}_m": "m" for i in range(1, 5)}, **{f"current_{i}_A": "A" for i in range(1, 5)}}
#: Shoe whose accelerometer gives each level's channel (0-based), its column in the sensors' noise.
_LEVEL_SHOE = {"acc_bottom_m_s2": 0, "acc_top_m_s2": 2}


def sensor_noise(params: SensorParams, n_ticks: int) -> np.ndarray:
    """The standard normals the sensor chain draws for ``n_ticks`` ticks, shape ``(n_ticks, 9)``.

    The same numbers as :class:`hoist_mj.model.sensors.Sensors` draws (its
    generator, its block size, one row per tick), whether or not a channel uses
    its noise.
    """
    rng = np.random.default_rng(params.seed)
    blocks = -(-n_ticks // _BLOCK)
    return np.concatenate([rng.standard_normal((_BLOCK, N_CHANNELS)) for _ in range(max(blocks, 1))])[:n_ticks]


def record_channels(result, config: Config) -> dict[str, np.ndarray]:
    """The record of a run (``cosim.run`` result) as :data:`RECORD_CHANNELS` -> array (SI, one value per tick)."""
    t = np.asarray(result["t"], dtype=float)
    sensors = config.scenario.sensors
    noise = sensor_noise(sensors, t.size)
    acc = np.asarray(result["acc"], dtype=float)
    pitch_v = np.asarray(result["container_v_at_shoe"], dtype=float) - np.asarray(result["v_c"], dtype=float)[:, None]
    out = {"time_s": t, "position_m": HoistCycle(config.scenario).height(t)}
    for name, shoe in _LEVEL_SHOE.items():
        true = acc + np.gradient(pitch_v[:, shoe], t)
        out[name] = true + sensors.acc_bias + sensors.acc_noise * noise[:, 1 + shoe]
    deflection = np.asarray(result["deflection"], dtype=float)
    current = np.asarray(result["current"], dtype=float)
    for i in range(4):
        out[f"stroke_{i + 1}_m"] = deflection[:, i] + sensors.stroke_noise * noise[:, 5 + i]
    for i in range(4):
        out[f"current_{i + 1}_A"] = current[:, i]
    return {name: out[name] for name in RECORD_CHANNELS}
