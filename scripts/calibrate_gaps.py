#!/usr/bin/env python
"""Measure how an open joint's knock grows with speed and width, on the MuJoCo prototype.

    python scripts/calibrate_gaps.py [--json]

The diagnosis (``hoist_mj.studies.diagnosis.gaps``) reads a joint's width from
the knock it gives the container at each shoe level's crossing.  The knock is
the roller rim's contact with the joint's far edge, which the analytic model
has no mass for, so it is measured here.  On the prototype its impulse grows
with the width and hardly with the speed, so the law is ``impulse = K w``; the
buffer passes the knock on more strongly the harder its MR damper is set, so
``K`` is measured with no damper fitted (``none``) and with the damper held at
0 A and at 1 A (``passive_off``, ``passive_on``): isolated joints of 20, 30
and 40 mm on both guides at 6, 9 and 12 m/s, the default plant, ideal sensors,
one constant-speed run per speed and damper state.  These runs are apart from
the validation shafts (docs/diagnosis.md): nothing here is drawn from their
seeds, plants or cycles.  The script prints ``K`` per level (the median of
impulse / w over the grid) and its spread, which bounds how well a width can
be read; the medians are ``IMPULSE_PER_WIDTH``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from hoist_mj.model.config_io import config_from_dict
from hoist_mj.model.record import record_from_run
from hoist_mj.sim import loop
from hoist_mj.studies.diagnosis.gaps import LEVELS, _spike_sum, knock_patterns

WIDTHS = (0.020, 0.030, 0.040)
SPEEDS = (6.0, 9.0, 12.0)
#: The damper states calibrated: no damper fitted, held at 0 A, held at 1 A.
STATES = {"none": "none", "0A": "passive_off", "1A": "passive_on"}


def measure(controller: str) -> dict:
    rows = []
    for v in SPEEDS:
        faults, z = [], 10.0
        for side in ("A", "B"):
            for w in WIDTHS:
                faults.append({"kind": "gap", "side": side, "position": z, "width": w})
                z += 3.0
        duration = float(np.ceil((z + 5.0) / v + 1.0))
        cfg = config_from_dict({"scenario": {"speed": v, "duration": duration}, "faults": faults})
        rec = record_from_run(loop.run(cfg, controller), cfg)
        h, dt = cfg.hoist, rec.dt
        sums = {"top": _spike_sum(rec.acc_top, dt), "bottom": _spike_sum(rec.acc_bottom, dt)}
        patterns = knock_patterns(h, dt)
        for f in faults:
            sign = 1.0 if f["side"] == "A" else -1.0
            row = {"speed_m_s": v, "side": f["side"], "width_m": f["width"]}
            for lv, off in (("top", h.l_h2), ("bottom", -h.l_h1)):
                zs = rec.position + off
                m = np.flatnonzero((zs > f["position"] - 0.01) & (zs < f["position"] + f["width"] + 0.03))
                proj = sign * (patterns[lv] @ np.vstack([sums["top"][m], sums["bottom"][m]]))
                impulse = float(proj.max() * dt)
                row[f"impulse_{lv}_m_s"] = impulse
                row[f"K_{lv}"] = impulse / f["width"]
            rows.append(row)
    out = {"rows": rows}
    for lv in LEVELS:
        k = np.array([r[f"K_{lv}"] for r in rows])
        out[f"K_{lv}_median"] = float(np.median(k))
        out[f"K_{lv}_spread"] = [float(np.percentile(k, 10)), float(np.percentile(k, 90))]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    out = {state: measure(controller) for state, controller in STATES.items()}
    if args.json:
        print(json.dumps(out, indent=1))
        return
    for state, res in out.items():
        for r in res["rows"]:
            print(f"{state:4s} v {r['speed_m_s']:4.1f}  {r['side']}  w {1e3 * r['width_m']:4.0f} mm  "
                  f"K top {r['K_top']:.2e}  bottom {r['K_bottom']:.2e}")
    for state, res in out.items():
        for lv in LEVELS:
            lo, hi = res[f"K_{lv}_spread"]
            print(f"{state:4s} K {lv}: median {res[f'K_{lv}_median']:.3e} m/s per m (10-90 %: {lo:.2e}-{hi:.2e})")


if __name__ == "__main__":
    main()
