"""``hoist-mj sensitivity``: its arguments, the run, and the table and comparison printed on the terminal."""

from __future__ import annotations

import sys
from pathlib import Path

from hoist_mj.cli.sweep_cmd import add_executor_arguments, exit_status, interrupted, print_warnings, spec_from_args
from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import dumps
from hoist_mj.model.config_io import load_config
from hoist_mj.sim.plants import PLANTS
from hoist_mj.studies.sensitivity import FACTORS, MARKS, PARAMETERS, peak_mechanism, run_sensitivity


def add_sensitivity_arguments(parser) -> None:
    """Arguments of ``hoist-mj sensitivity`` (the CLI adds --config, --out, --json)."""
    parser.add_argument("--plant", choices=PLANTS, default="prototype",
                        help="the MuJoCo prototype (default, as the paper) or the analytic model")
    parser.add_argument("--parameters", metavar="A,B,...",
                        help=f"comma-separated subset of {','.join(PARAMETERS)} (default: all; the fault's size "
                             "is named by the first fault's kind: step_height, bump_height, ramp_height, "
                             "bend_amplitude, gap_width, random_rms)")
    parser.add_argument("--factors", metavar="F,F,...",
                        help="multiples of each default, containing 1 (default: "
                             f"{','.join(f'{f:g}' for f in FACTORS)}, i.e. +/-50 %% plus +/-5 %% for the elasticity)")
    add_executor_arguments(parser)


def _floats(text: str, name: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ParameterError(f"--{name} {text!r} is invalid: allowed comma-separated numbers") from None


def format_table(table: dict) -> str:
    """One line per parameter: default, peaks at the range's ends and the default, elasticities, trend."""
    lines = [f"{'parameter':12s} {'default':>12s} {'unit':>7s} {'peak at 0.5x':>13s} {'at 1x':>9s} "
             f"{'at 1.5x':>9s} {'E (local)':>10s} {'E (range)':>10s}  trend"]
    for name, e in table.items():
        pk = dict(zip(e["factors"], e["impact_peak"], strict=True))

        def cell(f, pk=pk):
            v = pk.get(f)
            return f"{v:9.4f}" if v is not None else f"{'-':>9s}"
        lo, hi = e["factors"][0], e["factors"][-1]
        lines.append(f"{name:12s} {e['default']:12.5g} {e['unit']:>7s} {cell(lo):>13s} {cell(1.0)} {cell(hi)} "
                     f"{e['elasticity']:+10.3f} {e['range_elasticity']:+10.3f}  {e['trend']}")
    return "\n".join(lines)


def format_comparison(comparison: list[dict]) -> str:
    """One line per finding of the paper: the finding, whether ours agrees, and why."""
    return "\n".join(f"- paper: {c['finding']} -- ours {MARKS[c['agree']]}: {c['text']}" for c in comparison)


def cmd_sensitivity(args) -> int:
    """``hoist-mj sensitivity``: exit 0, 1 when some runs failed (reported, the rest written), 3 with
    ``--strict`` when some finished with a warning, 130 on Ctrl-C."""
    from hoist_mj.studies.sensitivity import fault_size_note, make_cases

    cfg = load_config(args.config)
    params = [p.strip() for p in args.parameters.split(",") if p.strip()] if args.parameters else None
    factors = _floats(args.factors, "factors") if args.factors else FACTORS
    if getattr(args, "retry_failed", False) and not args.resume:
        raise ParameterError("--retry-failed needs --resume")
    make_cases(cfg, params, factors, args.plant)  # every refusal (no fault, a bad name) before the folder
    note = fault_size_note(cfg)
    if note:
        print(f"hoist-mj sensitivity: note: {note}", file=sys.stderr)
    out = Path(args.out)
    try:
        res = run_sensitivity(cfg, out, parameters=params, factors=factors, plant_kind=args.plant,
                              spec=spec_from_args(args), resume=args.resume,
                              retry_failed=getattr(args, "retry_failed", False), force=getattr(args, "force", False),
                              show_progress=not args.json)
    except KeyboardInterrupt:
        return interrupted("sensitivity", out)
    from hoist_mj.views.sensitivity_figures import write_figures

    figures = write_figures(res.table, out)
    failures = res.sweep.failed
    status = exit_status(len(failures), len(res.sweep.warned), getattr(args, "strict", False))
    print_warnings(res.sweep.warned)
    if args.json:
        print(dumps({"parameters": res.table, "comparison": res.comparison,
                          "peak_mechanism": peak_mechanism(res.context),
                          "failures": [{"case": dict(r["overrides"]), "error": r["error"]} for r in failures],
                          "warnings": [{"case": dict(r["overrides"]), "warning": r["warnings"]}
                                       for r in res.sweep.warned],
                          "figures": [str(f) for f in figures]}))
        return status
    print(f"One-at-a-time sensitivity of the first-impact peak acceleration, {args.plant} plant, no control")
    print(f"  {len(res.sweep.cases)} runs ({len(res.sweep.executed)} run now, {len(res.sweep.skipped)} resumed), "
          f"{res.sweep.executor}, {res.sweep.wall_time_s:.1f} s")
    print("  E = d ln(peak) / d ln(parameter): local at the default, and secant over the whole range")
    print(format_table(res.table))
    mechanism = peak_mechanism(res.context)
    if mechanism:
        print(f"What makes the peak: {mechanism}")
    print("Against the paper's findings (its Fig 8):")
    print(format_comparison(res.comparison))
    for r in failures:
        print(f"  failed: {dict(r['overrides'])}: {r['error']}")
    print(f"Wrote {out}/sensitivity.json, sensitivity_summary.json, results.csv, "
          + ", ".join(f.name for f in figures))
    return status
