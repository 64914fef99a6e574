"""How bad each found fault is: the peak lateral acceleration it alone causes without control, and its band.

Each fault is run alone on the analytic model of the diagnosed plant, with no
damper, at the speed the record passed it (constant over the run), and the
largest |lateral acceleration| at the centre of mass is read against the
survey bands of :mod:`hoist_mj.studies.survey` (acceptable below 0.25 g, poor
to 0.5 g, critical above).  An open joint's knock is the rim's contact, which
the linear model lacks: its peak here is the model's and far below the
prototype's (docs/diagnosis.md), so a joint's band is a lower bound.
"""

from __future__ import annotations

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict, config_to_dict
from hoist_mj.model.params import Config
from hoist_mj.studies.survey import band_of

#: Guide (m) below the fault, and seconds after the lower rollers leave it, in each run.
LEAD = 2.0
TAIL_S = 1.5
#: Slowest speed (m/s) a fault is run at (a record passes some faults while starting or stopping).
MIN_SPEED = 0.5


def peak_without_control(fault, config: Config, speed: float) -> float:
    """Peak |lateral acceleration| (m/s^2) at the centre of mass: ``fault`` alone, no damper, ``speed`` m/s."""
    from hoist_mj.sim import loop

    h = config.hoist
    v = max(float(speed), MIN_SPEED)
    table = fault.as_table()
    a, b = fault.span()
    shift = (h.l_h2 + h.roller_radius + LEAD) - a
    key = "start" if "start" in table else "position"
    table[key] = table[key] + shift
    if "end" in table:
        table["end"] = table["end"] + shift
    span = (b - a) + h.l_h1 + h.l_h2 + 2.0 * h.roller_radius + LEAD
    dt = 0.001
    duration = round((span / v + TAIL_S) / dt) * dt
    data = config_to_dict(config)
    data["scenario"].update({"profile": "constant", "speed": v, "start_height": 0.0, "duration": duration,
                             "control_period": dt, "physics_timestep": 0.0005})
    data["damper"] = {}
    data["sensors"] = {}
    data["faults"] = [table]
    try:
        cfg = config_from_dict(data)
    except ParameterError:
        return float("nan")
    res = loop.run(cfg, "none", plant_kind="analytic")
    return float(np.max(np.abs(res["acc"])))


def rate(found: list, config: Config, heights: np.ndarray, speeds: np.ndarray) -> list:
    """``found`` (``FoundFault``) with ``peak_acc`` and ``band`` set; ``heights``/``speeds``: the record's centre
    of mass height (m) and speed (m/s) per sample (a fault is run at the mean speed its rollers met it)."""
    import dataclasses

    h = config.hoist
    out = []
    for f in found:
        a, b = f.position, f.position + f.size.get("length", f.size.get("width", 0.0))
        met = ((heights + h.l_h2 >= a) & (heights + h.l_h2 <= b + 0.2)) | \
              ((heights - h.l_h1 >= a) & (heights - h.l_h1 <= b + 0.2))
        v = float(np.mean(speeds[met])) if met.any() else float(np.median(speeds))
        peak = peak_without_control(f.fault(), config, v)
        band = band_of(peak) if np.isfinite(peak) else "unknown"
        out.append(dataclasses.replace(f, peak_acc=peak, band=band))
    return out


def maintenance_list(found: list) -> list[dict]:
    """The faults worst first (peak without control), each with its band and where it is."""
    ranked = sorted(found, key=lambda f: -(f.peak_acc if np.isfinite(f.peak_acc) else -1.0))
    return [{"rank": i + 1, "kind": f.kind, "side": f.side, "position_m": f.position, "band": f.band,
             "peak_acc_m_s2": f.peak_acc, "size_m": f.main_size, "confidence": f.confidence}
            for i, f in enumerate(ranked)]
