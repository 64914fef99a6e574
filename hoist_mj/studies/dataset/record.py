"""A run's record channels for a dataset sample: the record module's own, one column per channel.

The dataset writes each sample in the record format of ``docs/record.md``,
through the one module that reads and writes records,
:func:`hoist_mj.model.record.record_from_run`: the same channels, the same
sensor chain and the same noise stream as ``hoist-mj simulate --record``, so a
synthetic trip and a measured one look alike (``tests/studies/test_dataset_record.py``
holds a dataset sample to ``simulate --record``'s file for the same config).

Channels (SI, one row per control tick, 1 kHz at the default 1 ms period):

=====================  =====  ==================================================================
column                 unit   meaning
=====================  =====  ==================================================================
``time_s``             s      time from the segment's start
``position_m``         m      height of the container's centre of mass up the shaft (the encoder)
``acc_top_m_s2``       m/s^2  container lateral acceleration at the upper shoe level (+x: A to B)
``acc_bottom_m_s2``    m/s^2  the same at the lower shoe level
``stroke_i_m``         m      buffer deflection of shoe i (1, 2 lower on A, B; 3, 4 upper), + compression
``current_i_A``        A      current the damper controller commanded to shoe i's damper; **absent**
                              (``None``) for a sample without MR dampers (controller ``none``)
=====================  =====  ==================================================================

Each acceleration is the period's mean acceleration of the container at its
shoe, ``(V_k - V_(k-1))/T`` from the prototype's velocity sensor there (0 at
the first tick, which has no previous sample), plus the accelerometer's bias
and noise: what the controller's shoe accelerometers read in the sensor chain.
"""

from __future__ import annotations

import numpy as np

from hoist_mj.model.params import Config
from hoist_mj.model.record import COLUMNS, CURRENTS, UNITS, record_from_run

#: The record's columns, in the record format's order (every one a dataset column).
RECORD_CHANNELS = COLUMNS
#: Channel units (the suffix of each name).
CHANNEL_UNITS = dict(UNITS)
#: Channels a sample may lack (the run had no MR dampers): ``None`` in the dataset.
OPTIONAL_CHANNELS = CURRENTS


def record_channels(result, config: Config) -> dict[str, np.ndarray | None]:
    """The record of a run (``cosim.run`` result) as :data:`RECORD_CHANNELS` -> array (SI), ``None`` if absent."""
    cols = record_from_run(result, config, source="dataset sample").columns()
    return {name: cols.get(name) for name in RECORD_CHANNELS}
