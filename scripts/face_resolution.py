#!/usr/bin/env python
"""Short guide faults on both plants: the first-impact peak against the control tick (evidence for
models/VALIDATION.md, "Guide faces in the prototype").

For each fault (a built-in list of short bumps, bends and short-wavelength random irregularity, or
the faults of the configs given), runs the prototype and the analytic model with no damper force at
control periods of 1, 0.5 and 0.25 ms (physics step half of it) and prints the first-impact peak of
each, their ratio, the prototype's rim bounces and its resolution warnings.

    python scripts/face_resolution.py [CONFIG.toml ...] [--ticks 0.001,0.0005,0.00025]
"""

from __future__ import annotations

import argparse

from hoist_mj import cosim
from hoist_mj.metrics import impact_peak
from hoist_mj.model.config_io import config_from_dict, load_config, with_overrides

CASES = {
    "bump 5 mm x 20 mm": {"kind": "bump", "height": 0.005, "length": 0.02},
    "bump 40 mm x 1 mm": {"kind": "bump", "height": 0.04, "length": 0.001},
    **{f"bump 5 mm x {int(L * 1000)} mm": {"kind": "bump", "height": 0.005, "length": L}
       for L in (0.03, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1, 0.2, 0.5)},
    "bump 0.5 mm x 20 mm": {"kind": "bump", "height": 0.0005, "length": 0.02},
    **{f"bend 5 mm x {int(L * 1000)} mm": {"kind": "bend", "amplitude": 0.005, "length": L}
       for L in (0.01, 0.02, 0.03, 0.05)},
    "random 1 mm RMS, 0.02-0.1 m": {"kind": "random", "rms": 0.001, "wavelength_min": 0.02,
                                    "wavelength_max": 0.1, "start": 8.5, "end": 9.5},
    "random 1 mm RMS, 0.05-0.2 m": {"kind": "random", "rms": 0.001, "wavelength_min": 0.05,
                                    "wavelength_max": 0.2, "start": 8.5, "end": 9.5},
}


def peaks(cfg) -> tuple[float, float, int, list[str]]:
    out = {}
    for plant_kind in ("prototype", "analytic"):
        res = cosim.run(cfg, "none", plant_kind=plant_kind)
        out[plant_kind] = (impact_peak(res["t"], res["acc"], cfg), res.meta)
    meta = out["prototype"][1]
    warn = list(meta["events"].get("face_unresolved", []))
    return out["prototype"][0], out["analytic"][0], len(meta["events"]["brief_losses"]), warn


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="*")
    ap.add_argument("--ticks", default="0.001,0.0005,0.00025")
    args = ap.parse_args()
    ticks = [float(t) for t in args.ticks.split(",")]
    if args.configs:
        cases = {path: load_config(path) for path in args.configs}
    else:
        cases = {name: config_from_dict({"faults": [f if "start" in f else {"position": 8.5, **f}],
                                         "scenario": {"duration": 2.0}})
                 for name, f in CASES.items()}
    print(f"{'fault':32s} " + " ".join(f"{'tick ' + format(t * 1e3, 'g') + ' ms: P / A (ratio) bounces':>44s}"
                                       for t in ticks))
    for name, cfg in cases.items():
        row = []
        for t in ticks:
            c = with_overrides(cfg, {"scenario.control_period": t, "scenario.physics_timestep": t / 2})
            p, a, bounces, warn = peaks(c)
            row.append(f"{p:9.4g} / {a:9.4g} ({p / a:5.3f}) {bounces:3d}{' W' if warn else '  '}")
        print(f"{name:32s} " + " ".join(f"{r:>44s}" for r in row), flush=True)


if __name__ == "__main__":
    main()
