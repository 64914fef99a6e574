#!/usr/bin/env python
"""Rerun the diagnosis validation of docs/diagnosis.md: prototype records, the plant off by 10 %, the tables.

    python scripts/validate_diagnosis.py [--shafts N] [--first-seed S] [--identify-trips K] [--cache DIR]
                                         [--workers W] [--write-doc] [--json]

Draws ``N`` shafts (seeds ``S`` ...; the default 1000 onwards were never looked at while the estimator was
developed, on seeds 0-23), runs each on the MuJoCo prototype with the realistic chain (records cached by
content under ``--cache``: a rerun after an estimator change reuses them), diagnoses every record on the
nominal plant with strokes and from the accelerations alone, scores both against the true faults, runs
``identify`` on ``K`` 60 s trips, and prints the tables.  ``--write-doc`` puts them in docs/diagnosis.md
between its ``<!-- validation:begin -->`` and ``<!-- validation:end -->`` markers and the numbers in
docs/diagnosis_validation.json.  On this 2-core machine a record costs ~10 s to make (once), a diagnosis
~3-5 s.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "diagnosis.md"
RESULTS = ROOT / "docs" / "diagnosis_validation.json"
BEGIN, END = "<!-- validation:begin -->", "<!-- validation:end -->"
KINDS = ("step", "bump", "ramp", "bend", "gap")

#: The issue's targets: (key, comparison, value) per mode, on the population they are stated for.
TARGETS = {
    "strokes": [("precision", ">=", 0.98), ("recall", ">=", 0.98), ("position_error_median_m", "<=", 0.02),
                ("position_error_p95_m", "<=", 0.05), ("size_error_median", "<=", 0.05),
                ("kind_accuracy", ">=", 0.97), ("side_accuracy", ">=", 0.98)],
    "accelerations": [("precision", ">=", 0.95), ("recall", ">=", 0.95), ("kind_accuracy", ">=", 0.9),
                      ("size_error_median", "<=", 0.10)],
}


def _fmt(v, key=""):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if key.endswith("_m") and "size" not in key:
        return f"{100 * v:.1f} cm"
    if key.endswith("size_error_median_m"):
        return f"{1e3 * v:.2f} mm"
    if key in ("size_error_median",):
        return f"{100 * v:.1f} %"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def _met(v, op, target):
    if v is None or not math.isfinite(v):
        return "–"
    return "met" if (v >= target if op == ">=" else v <= target) else "**missed**"


def _no_gaps(summary: dict) -> dict:
    """The overall scores without the open joints (the issue's targets are on steps, bumps, ramps, bends)."""
    rows = [summary["per_kind"][k] for k in ("step", "bump", "ramp", "bend")]
    true = sum(r["true"] for r in rows)
    matched = sum(round(r["recall"] * r["true"]) for r in rows if r["true"])
    return {"true": true, "recall": matched / true if true else float("nan")}


def tables(v: dict, ident: dict | None) -> str:
    out = []
    n = v["n_shafts"]
    shafts = v["shafts"]
    lost = sum(s["contact_lost"] for s in shafts)
    ctrl = {}
    for s in shafts:
        ctrl[s["controller"]] = ctrl.get(s["controller"], 0) + 1
    faults = sum(s["faults"] for s in shafts)
    out += [f"Seeds {v['first_seed']}-{v['first_seed'] + n - 1}: {n} shafts, {faults} faults, controllers "
            + ", ".join(f"{k} {c}" for k, c in sorted(ctrl.items())) + f"; {lost} shaft(s) lost roller contact "
            f"for more than 5 ms somewhere. Simulation code {v['simulation_code']}.", ""]
    for mode, label in (("strokes", "With strokes"), ("accelerations", "Accelerations only (sides read as A|B)")):
        m = v["modes"][mode]
        big, every = m["at_least_5mm"], m["all"]
        out += [f"### {label}", "",
                "| score | population of the target (shape faults >= 5 mm, gaps >= 20 mm) | every fault | target | |",
                "|---|---|---|---|---|"]
        for key, op, target in TARGETS[mode]:
            val = big[key]
            tgt = f"{op} {_fmt(target, key) if key.endswith('_m') or 'size' in key else target}"
            out.append(f"| {key.replace('_', ' ')} | {_fmt(val, key)} | {_fmt(every[key], key)} | {tgt} | "
                       f"{_met(val, op, target)} |")
        extra = ["position_error_median_m", "position_error_p95_m", "size_error_median_m", "side_accuracy"]
        for key in extra:
            if all(key != k for k, _, _ in TARGETS[mode]):
                out.append(f"| {key.replace('_', ' ')} | {_fmt(big[key], key)} | {_fmt(every[key], key)} | | |")
        shapes = m["shapes_at_least_5mm"]
        out.append("| *the same, steps, bumps, ramps and bends alone (no joints):* | | | | |")
        for key, op, target in TARGETS[mode]:
            val = shapes[key]
            out.append(f"| {key.replace('_', ' ')} | {_fmt(val, key)} | | | {_met(val, op, target)} |")
        out.append(f"| diagnosis wall time per shaft (mean / max) | {m['diagnose_wall_time_s']['mean']:.1f} s / "
                   f"{m['diagnose_wall_time_s']['max']:.1f} s | | | |")
        out += ["", f"Per kind ({label.lower()}); recall per size band as found / true:", "",
                "| kind | true | recall | precision | kind acc. | position median / 95th | size error median | "
                "size bands | detection limit (90 % recall) |", "|---|---|---|---|---|---|---|---|---|"]
        for k in KINDS:
            r = every["per_kind"][k]
            bands = "; ".join(f"{b}: {x['found']}/{x['true']}" for b, x in r["recall_by_band"].items())
            lim = r["detection_limit_m"]
            out.append(f"| {k} | {r['true']} | {_fmt(r['recall'])} | {_fmt(r['precision'])} | "
                       f"{_fmt(r['kind_accuracy'])} | {_fmt(r['position_error_median_m'], 'x_m')} / "
                       f"{_fmt(r['position_error_p95_m'], 'x_m')} | "
                       f"{_fmt(r['size_error_median'], 'size_error_median')} | {bands} | "
                       f"{'none reached' if lim is None else f'{1e3 * lim:g} mm'} |")
        conf = every["confusion"]
        out += ["", "Confusion (true kind: found kinds of the matched faults): "
                + "; ".join(f"{t}: " + ", ".join(f"{f} {c}" for f, c in sorted(row.items()))
                            for t, row in sorted(conf.items())), ""]
        gap = big["per_kind"]["gap"]
        out += [f"Open joints of 20 mm and wider: recall {_fmt(gap['recall'])} (target 0.9: "
                f"{_met(gap['recall'], '>=', 0.9)}), precision {_fmt(gap['precision'])}, position median "
                f"{_fmt(gap['position_error_median_m'], 'x_m')}, width error median "
                f"{_fmt(gap['size_error_median'], 'size_error_median')}.", ""]
    if ident:
        s = ident["summary"]
        out += ["### identify: m and k_r from a 60 s trip over three known faults", "",
                "| trip | controller | plant (m, k_r) | background (mm RMS, A/B) | m error | k_r error |",
                "|---|---|---|---|---|---|"]
        for t in ident["trips"]:
            bg = "/".join(f"{1e3 * r:.2f}" for r in t["irregularity_rms_m"])
            out.append(f"| {t['seed']} | {t['controller']} | {100 * (t['mass_factor'] - 1):+.0f} %, "
                       f"{100 * (t['k_r_factor'] - 1):+.0f} % | {bg} | {100 * t['m']['error']:+.2f} % | "
                       f"{100 * t['k_r']['error']:+.2f} % |")
        out += ["", "| | median abs. error | largest | within 3 % | target |", "|---|---|---|---|---|"]
        for p in ("m", "k_r"):
            x = s[p]
            out.append(f"| {p} | {100 * x['median_abs_error']:.2f} % | {100 * x['max_abs_error']:.2f} % | "
                       f"{100 * x['within_3pct']:.0f} % of trips | within 3 %: "
                       f"{'met' if x['within_3pct'] == 1.0 else '**missed**'} |")
        out.append("")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--shafts", type=int, default=60)
    p.add_argument("--first-seed", type=int, default=1000)
    p.add_argument("--identify-trips", type=int, default=6)
    p.add_argument("--cache", default=str(ROOT / "out" / "diagnosis_cache"))
    p.add_argument("--workers", type=int, default=1,
                   help="processes for the shafts (the numbers are the same; the wall times per shaft are not)")
    p.add_argument("--write-doc", action="store_true")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    from hoist_mj.io_safe import dumps, write_json, write_text
    from hoist_mj.studies.diagnosis.validation import run_identify_validation, run_validation

    t0 = time.perf_counter()

    def say(msg):
        print(msg, file=sys.stderr, flush=True)

    v = run_validation(args.shafts, args.first_seed, cache_dir=Path(args.cache), progress=say, workers=args.workers)
    ident = (run_identify_validation(args.identify_trips, args.first_seed, cache_dir=Path(args.cache), progress=say)
             if args.identify_trips else None)
    text = tables(v, ident)
    doc = {"validation": v, "identify": ident, "wall_time_s": time.perf_counter() - t0}
    if args.json:
        print(dumps(doc))
    else:
        print(text)
    if args.write_doc:
        write_json(RESULTS, doc)
        body = DOC.read_text(encoding="utf-8")
        a, b = body.index(BEGIN) + len(BEGIN), body.index(END)
        write_text(DOC, body[:a] + "\n" + text + "\n" + body[b:])
        say(f"wrote {DOC} and {RESULTS}")


if __name__ == "__main__":
    main()
