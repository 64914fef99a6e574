"""``hoist-mj sweep``: its arguments (and the executor arguments the sensitivity shares), the run, the terminal table.

Exit status: 0 when every case ran cleanly, 1 when some failed, 3 with
``--strict`` when none failed but some finished with a warning, 130 on Ctrl-C
(one line saying what was kept).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

from hoist_mj.cli.common import EXIT_INTERRUPTED
from hoist_mj.cli.common import EXIT_WARNINGS as EXIT_WARNING  # the command's name for it
from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import dumps
from hoist_mj.model.config_io import config_to_dict, load_config
from hoist_mj.sim.plants import PLANTS
from hoist_mj.studies.metrics import pct_text
from hoist_mj.studies.sweep import (
    BASELINE,
    ExecutorSpec,
    SweepResult,
    check_controllers,
    load_grid,
    load_records,
    make_cases,
    run_sweep,
)
from hoist_mj.studies.sweep.events import warning_text
from hoist_mj.studies.sweep.store import update_manifest

#: Warnings printed one per line on stderr; the rest are counted (all are in results.csv).
MAX_WARNING_LINES = 20


def add_executor_arguments(parser) -> None:
    """``--workers N`` / ``--dask-local N`` / ``--dask ADDRESS``, ``--resume`` and ``--retry-failed``."""
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N",
                   help=f"local worker processes (default: all {os.cpu_count()} cores; 1 = serial, in process)")
    g.add_argument("--dask-local", type=int, metavar="N", help="start a dask.distributed LocalCluster of N workers")
    g.add_argument("--dask", metavar="ADDRESS", help="connect to a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    parser.add_argument("--resume", action="store_true",
                        help="skip the cases already recorded in --out (finished or failed)")
    parser.add_argument("--retry-failed", action="store_true", help="with --resume, run the failed cases again")
    parser.add_argument("--force", action="store_true",
                        help="delete the case records already in --out and start again (with --resume: delete "
                             "only those of other cases)")
    add_strict_argument(parser)


def add_strict_argument(parser) -> None:
    """``--strict``: a run with warnings (contact lost, end stop, energy runaway) exits with status 3."""
    if "--strict" in parser._option_string_actions:  # the CLI may already give it to every command
        return
    parser.add_argument("--strict", action="store_true",
                        help=f"exit with status {EXIT_WARNING} when a case finished with a warning "
                             "(contact lost, end stop hit, energy runaway)")


def add_sweep_arguments(parser) -> None:
    """Arguments of ``hoist-mj sweep`` (the CLI adds --config, --out, --json)."""
    parser.add_argument("--grid", required=True, metavar="FILE", help="TOML grid: [grid] dotted keys -> lists, "
                        "controllers = [...]")
    parser.add_argument("--plant", choices=PLANTS, default=None,
                        help="the MuJoCo prototype (default, or the grid file's plant) or the analytic model")
    parser.add_argument("--no-baseline", action="store_true",
                        help="do not add the 'none' controller when the grid lacks it (no reductions then)")
    add_executor_arguments(parser)


def spec_from_args(args) -> ExecutorSpec:
    """The executor the command line chose."""
    return ExecutorSpec(workers=getattr(args, "workers", None), dask_local=getattr(args, "dask_local", None),
                        dask_address=getattr(args, "dask", None))


def _dump(obj) -> str:
    return dumps(obj)


def format_rows(result: SweepResult, grid_keys: Sequence[str], limit: int = 40) -> str:
    """The first ``limit`` rows as a fixed-width table: grid values, controller, RMS, max, impact, reduction, status."""
    head = [*grid_keys, "controller", "RMS", "max", "impact", "RMS red.", "status"]
    lines = ["  ".join(f"{h:>14s}" for h in head)]
    for rec in result.records[:limit]:
        ov = dict((k, v) for k, v in rec["overrides"])
        m = rec.get("metrics") or {}
        red = result.reductions.get(rec["key"], {})
        cells = [f"{ov.get(k)!s:>14s}" for k in grid_keys] + [f"{rec['controller']:>14s}"]
        for k in ("rms", "max", "impact_peak"):
            cells.append(f"{m[k]:14.4f}" if k in m else f"{'':>14s}")
        cells.append(pct_text(red["rms_reduction_pct"], 13) if "rms_reduction_pct" in red else f"{'':>14s}")
        cells.append(f"{rec['status']:>14s}")
        lines.append("  ".join(cells))
    if len(result.records) > limit:
        lines.append(f"  ... {len(result.records) - limit} more rows in results.csv")
    return "\n".join(lines)


def interrupted_hint(out: Path) -> str:
    """What an interruption kept, and how to finish."""
    n = len(load_records(out))
    return f"{n} finished case(s) kept in {out}/cases; rerun the same command with --resume to finish"


def interrupted(command: str, out: Path) -> int:
    """The one line printed on Ctrl-C; returns the exit status."""
    print(f"hoist-mj {command}: interrupted; {interrupted_hint(out)}", file=sys.stderr)
    return EXIT_INTERRUPTED


def print_warnings(records: Sequence[dict]) -> None:
    """``warning: <case> <controller>: <events>`` on stderr, one line per case (at most ``MAX_WARNING_LINES``)."""
    for rec in records[:MAX_WARNING_LINES]:
        print(f"warning: {dict(rec['overrides'])} {rec['controller']}: {warning_text(rec['warnings'])}",
              file=sys.stderr)
    if len(records) > MAX_WARNING_LINES:
        print(f"warning: ... and {len(records) - MAX_WARNING_LINES} more case(s) with warnings "
              "(the warning column of results.csv)", file=sys.stderr)


def exit_status(n_failed: int, n_warned: int, strict: bool) -> int:
    """1 if a case failed, else 3 under ``strict`` if one has a warning, else 0."""
    if n_failed:
        return 1
    return EXIT_WARNING if strict and n_warned else 0


def cmd_sweep(args) -> int:
    """``hoist-mj sweep``: exit 0 when every case ran, 1 when some failed (the table is complete either way)."""
    from hoist_mj.views.sweep_heatmap import heatmap

    base = load_config(args.config)
    grid, controllers, grid_plant_kind = load_grid(args.grid)
    plant_kind = args.plant or grid_plant_kind or "prototype"
    check_controllers(controllers)
    added = []
    if BASELINE not in controllers and not args.no_baseline:
        controllers = [BASELINE, *controllers]
        added = [BASELINE]
    if args.retry_failed and not args.resume:
        raise ParameterError("--retry-failed needs --resume")
    cases = make_cases(base, grid, controllers, plant_kind)
    spec = spec_from_args(args)
    out = Path(args.out)
    manifest = {"grid": grid, "controllers": controllers, "added_baseline": added, "plant": plant_kind,
                "base_config": config_to_dict(base)}
    try:
        res = run_sweep(cases, out, spec, resume=args.resume, retry_failed=args.retry_failed,
                        force=getattr(args, "force", False), show_progress=not args.json, grid_keys=list(grid),
                        manifest=manifest)
    except KeyboardInterrupt:
        return interrupted("sweep", out)
    fig = heatmap(res, grid, out / "heatmap_rms_reduction.png")
    summary = update_manifest(out, heatmap=str(fig) if fig else None)
    status = exit_status(len(res.failed), len(res.warned), getattr(args, "strict", False))
    print_warnings(res.warned)
    if args.json:
        print(_dump(summary))
        return status
    print(f"Sweep of {len(cases)} cases ({' x '.join(str(len(v)) for v in grid.values())} grid points x "
          f"{len(controllers)} controllers) on the {plant_kind} plant, {res.executor}")
    if added:
        print("  added controller 'none' as the baseline for the RMS/mean/max reductions")
    print(f"  ran {len(res.executed)}, skipped {len(res.skipped)} already done, {len(res.failed)} failed, "
          f"{len(res.warned)} with warnings, in {res.wall_time_s:.1f} s ({summary['cases_per_s']:.2f} cases/s)")
    print("Container acceleration after the last shoe passes the fault (m/s^2):")
    print(format_rows(res, list(grid)))
    for f in summary["failed"]:
        print(f"  failed: {f['case']} {f['controller']}: {f['error']}")
    print(f"Wrote {out}/results.csv, {out}/cases/*.json, {out}/sweep.json" + (f", {Path(fig).name}" if fig else ""))
    return status
