#!/usr/bin/env python
"""The open joints' significance gates on the development shafts: joint and overall scores over a small grid.

    python scripts/study_gap_gates.py [--shafts N] [--first-seed S] [--cache DIR] [--json]
                                      [--detail SUM,UPPER,LOWER]

The open-joint finder (``hoist_mj.studies.diagnosis.gaps``) reports a joint where the knocks of its two
crossings sum to ``THRESHOLD`` robust sigmas, the upper one reaching ``TOP_MIN`` and the lower one
``LEVEL_MIN``.  This study varies those three gates on the **development** shafts (seeds 0-23, the ones the
estimator was developed on; never the held-out 1000 onwards), each record made on the MuJoCo prototype as
the validation makes it (``validation.shaft_record``, the same cache).  Each record is diagnosed once per
mode (with strokes, accelerations only); the open-joint finder, which runs last on what the shape search
found and changes nothing before it, is then rerun on its captured inputs for every grid point, and the
whole diagnosis (shape faults plus that point's joints) scored as the validation scores it.

The grid: each gate one step either side of its current value (the sum 7, 8, 9 and 6; the upper crossing
4, 5, 6; the lower crossing 1.5, 2.0, 2.3, 3.0), every combination.

The criterion, fixed before any number was seen: a setting other than the current one is adopted only if,
on these shafts and in **both** modes, (a) more open joints of 20 mm and wider are found, and (b) the
overall precision on the target population (shape faults >= 5 mm, joints >= 20 mm) is not lower, nor the
overall recall.  Among those, the most joints >= 20 mm found over both modes; then the highest overall
precision (summed over the modes); then the smallest move from the current gates (sum of the changes in
sigmas).  If none qualifies, the current gates stay.

``--detail`` lists, for one setting against the current one, the joints each finds that the other does not
(with the true fault each is matched to, or the nearest true fault if false), and the true joints of 20 mm
and wider that the setting misses.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODES = ("strokes", "accelerations")
THRESHOLDS = (6.0, 7.0, 8.0, 9.0)
TOP_MINS = (4.0, 5.0, 6.0)
LEVEL_MINS = (1.5, 2.0, 2.3, 3.0)


def diagnose_captured(n_shafts: int, first_seed: int, cache_dir: Path, progress) -> list[dict]:
    """Per shaft and mode: the true faults, the shape faults found, and the open-joint finder's inputs."""
    from hoist_mj.studies.diagnosis import gaps
    from hoist_mj.studies.diagnosis.estimator import diagnose
    from hoist_mj.studies.diagnosis.shafts import ShaftSpec, draw_shaft
    from hoist_mj.studies.diagnosis.validation import shaft_record

    real = gaps.find_gaps
    out = []
    for seed in range(first_seed, first_seed + n_shafts):
        shaft = draw_shaft(seed, ShaftSpec())
        rec, meta = shaft_record(shaft, cache_dir)
        row = {"seed": seed, "truth": shaft.faults, "contact_lost": bool(meta["events"]["contact_lost"]),
               "controller": shaft.controller, "modes": {}}
        for mode in MODES:
            captured = {}

            def spy(*args, captured=captured, **kwargs):
                captured["args"], captured["kwargs"] = args, kwargs
                return real(*args, **kwargs)

            gaps.find_gaps = spy
            try:
                d = diagnose(rec if mode == "strokes" else rec.without("strokes"), shaft.nominal,
                             use_strokes=mode == "strokes")
            finally:
                gaps.find_gaps = real
            shapes = [f for f in d.faults if f.kind != "gap"]
            # The same joints (in position order; repr, since a NaN field is unequal to itself).
            joints = repr([f.as_dict() for f in d.faults if f.kind == "gap"])
            again = repr([f.as_dict() for f in sorted(real(*captured["args"], **captured["kwargs"], gates=gaps.Gates()),
                                                      key=lambda f: f.position)])
            if again != joints:
                raise RuntimeError(f"seed {seed} {mode}: the joints rerun at the current gates differ from the "
                                   f"diagnosis's own")
            row["modes"][mode] = {"shapes": shapes, "args": captured["args"], "kwargs": captured["kwargs"]}
        out.append(row)
        if progress:
            progress(f"shaft {seed}: {shaft.controller}, {len(shaft.faults)} faults "
                     f"({sum(f.kind == 'gap' for f in shaft.faults)} joints)")
    return out


def score(shafts: list[dict], gates) -> dict:
    """The validation's scores of every shaft's diagnosis with the joints found at ``gates``, per mode."""
    from hoist_mj.studies.diagnosis import gaps
    from hoist_mj.studies.diagnosis.scoring import summarise
    from hoist_mj.studies.diagnosis.shafts import LOCAL_KINDS
    from hoist_mj.studies.diagnosis.validation import target_population

    out = {}
    for mode in MODES:
        rows = []
        for s in shafts:
            m = s["modes"][mode]
            found = m["shapes"] + gaps.find_gaps(*m["args"], **m["kwargs"], gates=gates)
            found.sort(key=lambda f: f.position)
            rows.append({"truth": s["truth"], "found": found, "seed": s["seed"], "contact_lost": s["contact_lost"]})
        every = summarise(rows, mode == "strokes", LOCAL_KINDS)
        target = summarise(target_population(rows), mode == "strokes", LOCAL_KINDS)
        g20, gall = target["per_kind"]["gap"], every["per_kind"]["gap"]
        out[mode] = {
            "joints_20mm_true": g20["true"], "joints_20mm_found": round(g20["recall"] * g20["true"]),
            "joint_recall_20mm": g20["recall"], "joint_precision_20mm": g20["precision"],
            "joint_recall_all": gall["recall"], "joint_precision_all": gall["precision"],
            "joints_found_false": gall["false"],
            "precision": target["precision"], "recall": target["recall"],
            "precision_all": every["precision"], "recall_all": every["recall"],
            "matched": target["matched"], "found": target["found_faults"],
        }
    return out


def _describe(f, truth) -> str:
    from hoist_mj.studies.diagnosis.scoring import main_size

    near = min(truth, key=lambda t: abs(t.position - f.position), default=None)
    d = f.details
    where = (f"nearest true {near.kind} {1e3 * main_size(near):+.1f} mm on {near.side} at "
             f"{near.position - f.position:+.2f} m" if near is not None else "no true fault")
    return (f"{f.side} {f.position:.2f} m, {1e3 * f.main_size:.0f} mm, sigmas {d['knock_top_sigma']:.2f} + "
            f"{d['knock_bottom_sigma']:.2f} = {d['significance']:.2f}; {where}")


def detail(shafts: list[dict], gates) -> str:
    """The joints found at ``gates`` and not at the current ones (and the reverse), matched or false, per mode;
    and the true joints >= 20 mm missed at ``gates``."""
    from hoist_mj.studies.diagnosis import gaps
    from hoist_mj.studies.diagnosis.scoring import main_size, match
    from hoist_mj.studies.diagnosis.validation import TARGET_GAP_WIDTH

    out = []
    for mode in MODES:
        out.append(f"{mode}:")
        for s in shafts:
            m = s["modes"][mode]
            runs = {}
            for name, g in (("current", gaps.Gates()), ("setting", gates)):
                found = sorted(m["shapes"] + gaps.find_gaps(*m["args"], **m["kwargs"], gates=g),
                               key=lambda f: f.position)
                pairs, missed, false = match(list(s["truth"]), found, mode == "strokes")
                runs[name] = {"joints": {round(f.position, 3): f for f in found if f.kind == "gap"},
                              "matched": {id(x.found): x.true for x in pairs}, "missed": missed}
            cur, new = runs["current"], runs["setting"]
            for label, a, b in (("added", new, cur), ("dropped", cur, new)):
                for z, f in a["joints"].items():
                    if z in b["joints"]:
                        continue
                    t = a["matched"].get(id(f))
                    what = (f"matches true {t.kind} {1e3 * main_size(t):.1f} mm on {t.side}" if t is not None
                            else "FALSE")
                    out.append(f"  seed {s['seed']} ({s['controller']}) {label}: {what}: "
                               f"{_describe(f, s['truth'])}")
            for t in new["missed"]:
                if t.kind == "gap" and main_size(t) >= TARGET_GAP_WIDTH:
                    out.append(f"  seed {s['seed']} ({s['controller']}) missed: true joint {1e3 * main_size(t):.1f} "
                               f"mm on {t.side} at {t.position:.2f} m")
    return "\n".join(out)


def choose(grid: list[dict], current: dict) -> dict | None:
    """The setting the module docstring's criterion adopts, or None (the current gates stay)."""
    def ok(r):
        return all(r["scores"][m]["joints_20mm_found"] > current["scores"][m]["joints_20mm_found"]
                   and r["scores"][m]["precision"] >= current["scores"][m]["precision"]
                   and r["scores"][m]["recall"] >= current["scores"][m]["recall"] for m in MODES)

    def move(r):
        return sum(abs(r["gates"][k] - current["gates"][k]) for k in r["gates"])

    good = [r for r in grid if r is not current and ok(r)]
    if not good:
        return None
    return min(good, key=lambda r: (-sum(r["scores"][m]["joints_20mm_found"] for m in MODES),
                                    -sum(r["scores"][m]["precision"] for m in MODES), move(r)))


def table(grid: list[dict], current: dict, chosen: dict | None) -> str:
    """One row per setting; each cell "with strokes / accelerations only"."""
    n = current["scores"]["strokes"]["joints_20mm_true"]
    out = [f"| sum | upper | lower | joints >= 20 mm found (of {n}) | joint recall, all widths | joint precision "
           "(>= 20 mm) | false joints (all widths) | precision | recall | precision, every fault | "
           "recall, every fault |", "|" + "---|" * 11]

    def cell(r, key, fmt):
        return " / ".join(format(r["scores"][m][key], fmt) for m in MODES)

    for r in grid:
        g = r["gates"]
        mark = " (current)" if r is current else (" (chosen)" if r is chosen else "")
        out.append(f"| {g['threshold']:g}{mark} | {g['top_min']:g} | {g['level_min']:g} | "
                   f"{cell(r, 'joints_20mm_found', 'd')} | {cell(r, 'joint_recall_all', '.3f')} | "
                   f"{cell(r, 'joint_precision_20mm', '.3f')} | {cell(r, 'joints_found_false', 'd')} | "
                   f"{cell(r, 'precision', '.3f')} | {cell(r, 'recall', '.3f')} | "
                   f"{cell(r, 'precision_all', '.3f')} | {cell(r, 'recall_all', '.3f')} |")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--shafts", type=int, default=24)
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--cache", default=str(ROOT / "out" / "diagnosis_cache"))
    p.add_argument("--json", action="store_true")
    p.add_argument("--detail", help="SUM,UPPER,LOWER (sigmas): list that setting's joints against the current ones")
    args = p.parse_args()
    setting = None
    if args.detail is not None:
        try:
            setting = tuple(float(x) for x in args.detail.split(","))
        except ValueError:
            setting = ()
        if len(setting) != 3 or not all(0.0 <= x < 1e3 for x in setting):
            p.error(f"--detail {args.detail!r}: allowed three numbers SUM,UPPER,LOWER in robust sigmas, 0-1000")
    if args.shafts < 1:
        p.error(f"--shafts {args.shafts}: allowed a whole number of shafts >= 1")
    if args.first_seed < 0:
        p.error(f"--first-seed {args.first_seed}: allowed a seed >= 0")
    if args.first_seed + args.shafts > 1000:
        p.error(f"--first-seed {args.first_seed} with --shafts {args.shafts} reaches seed "
                f"{args.first_seed + args.shafts - 1}; allowed the development seeds below 1000 only (the "
                f"held-out ones must not choose the gates)")
    from hoist_mj.io_safe import dumps
    from hoist_mj.studies.diagnosis.gaps import Gates

    t0 = time.perf_counter()

    def say(msg):
        print(msg, file=sys.stderr, flush=True)

    shafts = diagnose_captured(args.shafts, args.first_seed, Path(args.cache), say)
    if setting is not None:
        print(detail(shafts, Gates(*setting)))
        return
    base = Gates()
    grid, current = [], None
    for th, top, low in itertools.product(THRESHOLDS, TOP_MINS, LEVEL_MINS):
        g = Gates(threshold=th, top_min=top, level_min=low)
        r = {"gates": {"threshold": th, "top_min": top, "level_min": low}, "scores": score(shafts, g)}
        grid.append(r)
        if g == base:
            current = r
    if current is None:
        raise RuntimeError(f"the current gates {base} are not on the grid")
    chosen = choose(grid, current)
    if args.json:
        print(dumps({"seeds": [args.first_seed, args.first_seed + args.shafts - 1], "grid": grid,
                     "current": current["gates"], "chosen": chosen["gates"] if chosen else None,
                     "wall_time_s": time.perf_counter() - t0}))
        return
    print(f"Seeds {args.first_seed}-{args.first_seed + args.shafts - 1} (development), "
          f"{sum(len(s['truth']) for s in shafts)} faults, "
          f"{sum(f.kind == 'gap' for s in shafts for f in s['truth'])} open joints; "
          f"precision and recall on the target population unless 'every fault'; each cell with strokes / "
          f"accelerations only.\n")
    print(table(grid, current, chosen))
    print()
    print("chosen: " + (", ".join(f"{k} {v:g}" for k, v in chosen["gates"].items()) if chosen
                        else "none (the current gates stay)"))


if __name__ == "__main__":
    main()
