"""``hoist-mj benchmark``: every control law tuned with one budget, scored on held-out shafts, ideal and realistic."""

from __future__ import annotations

import os
import sys
import time

from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import check_out_dir, dumps, write_json, write_text
from hoist_mj.progress import progress_bar
from hoist_mj.studies.benchmark import LEADERBOARDS
from hoist_mj.studies.metrics import pct_text

DEFAULT_BUDGET = 20
#: Largest seed: the tuners' seeds are drawn from it and each law's name (benchmark.tuner_seed).
MAX_SEED = 2 ** 32 - 1


def realism(label: str) -> dict:
    """The hardware of leaderboard ``label`` (:func:`hoist_mj.studies.benchmark.hardware`)."""
    from hoist_mj.studies.benchmark import hardware

    return hardware(label)


def add_benchmark_arguments(p) -> None:
    p.add_argument("--scenarios", metavar="FILE", help="scenario file: [train.NAME] and [heldout.NAME] tables "
                                                     "(default: examples/benchmark.toml)")
    p.add_argument("--budget", type=int, default=DEFAULT_BUDGET, metavar="N",
                   help=f"tuning trials per controller with free parameters (default {DEFAULT_BUDGET})")
    p.add_argument("--controllers", metavar="LIST", help="comma-separated controllers (default: every registered one)")
    p.add_argument("--leaderboards", default=",".join(LEADERBOARDS), metavar="LIST",
                   help="which leaderboards: ideal (the paper's assumptions), realistic (damper lag and real sensors)")
    p.add_argument("--plant", default="prototype", help="plant the laws are tuned and scored on (default prototype)")
    p.add_argument("--seed", type=int, default=0, help="seed of the tuners (each law's is drawn from it and its name)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N",
                   help=f"local worker processes (default: all {os.cpu_count()} cores; 1 = serial, in process)")
    g.add_argument("--dask-local", type=int, metavar="N", help="start a dask.distributed LocalCluster of N workers")
    g.add_argument("--dask", metavar="ADDRESS", help="connect to a running Dask scheduler, e.g. tcp://10.0.0.5:8786")


def _markdown(board: dict) -> str:
    def order(kv):
        v = kv[1]["heldout_mean"]
        return (v is None, v if v is not None else 0.0)

    def num(v, fmt=".3f"):
        return "n/a" if v is None else format(v, fmt)

    rows = sorted(board["controllers"].items(), key=order)
    lines = [f"# Controller benchmark: {board['leaderboard']}", "",
             f"Objective: {board['objective']}.", "",
             f"Hardware ({board['leaderboard']}, applied over every scenario): {board['hardware']}.", "",
             f"Budget: {board['budget']} tuning trials per law with free parameters; plant: {board['plant']}; "
             f"trained on {', '.join(board['scenarios']['train'])}; scored on the held-out "
             f"{', '.join(board['scenarios']['heldout'])}.", "",
             "| rank | controller | held-out score | train score | RMS red. (%) | peak red. (%) | energy (J) | "
             "chatter (A/s) | tuned parameters |",
             "|---|---|---|---|---|---|---|---|---|"]
    for rank, (name, c) in enumerate(rows, 1):
        h = list(c["heldout"].values())

        def mean(k, h=h):
            defined = [x[k] for x in h if x[k] is not None]
            return sum(defined) / len(defined) if defined else None

        params = ", ".join(f"{k} = {v:.4g}" for k, v in c["tuned_params"].items()) or "(nothing to tune)"
        warn = " ⚠" if any(x["warnings"] for x in h) else ""
        lines.append(f"| {rank} | `{name}`{warn} | {num(c['heldout_mean'])} | {num(c['train_score'])} | "
                     f"{pct_text(mean('rms_reduction_pct'), 0).rstrip('% ')} | "
                     f"{pct_text(mean('peak_reduction_pct'), 0).rstrip('% ')} | "
                     f"{mean('damper_energy'):.1f} | {mean('chatter'):.1f} | {params} |")
    lines += ["", "Per held-out scenario (score):", "",
              "| controller | " + " | ".join(board["scenarios"]["heldout"]) + " |",
              "|---|" + "---|" * len(board["scenarios"]["heldout"])]
    for name, c in rows:
        lines.append(f"| `{name}` | " + " | ".join(num(c['heldout'][s]['score'])
                                                  for s in board["scenarios"]["heldout"]) + " |")
    return "\n".join(lines) + "\n"


def cmd_benchmark(args) -> int:
    import controllers
    from hoist_mj.cli.common import controller_names, load_args_config
    from hoist_mj.cli.sweep_cmd import spec_from_args
    from hoist_mj.model.config_io import config_to_dict
    from hoist_mj.sim.plants import check_plant
    from hoist_mj.studies.benchmark import hardware_given, load_scenarios, run_benchmark
    from hoist_mj.studies.sweep import SerialExecutor, executor
    from hoist_mj.views import benchmark_figures

    if isinstance(args.budget, bool) or args.budget < 1:
        raise ParameterError(f"--budget {args.budget} is invalid: allowed an integer >= 1 (trials per controller)")
    labels = [s.strip() for s in args.leaderboards.split(",")]
    bad = [s for s in labels if s not in LEADERBOARDS]
    if bad or not labels:
        raise ParameterError(f"--leaderboards {args.leaderboards!r} is invalid: allowed a comma-separated list of "
                             f"{', '.join(LEADERBOARDS)}")
    check_plant(args.plant)
    names = controller_names(args.controllers, "--controllers") if args.controllers else list(controllers.NAMES)
    if not 0 <= args.seed <= MAX_SEED:
        raise ParameterError(f"--seed {args.seed} is invalid: allowed an integer from 0 to {MAX_SEED}")
    spec = spec_from_args(args)  # a bad --workers is refused before --out is created
    base = load_args_config(args)
    scen = load_scenarios(args.scenarios, base=config_to_dict(base))
    for where in hardware_given(args.scenarios, base):
        print(f"hoist-mj benchmark: warning: {where} sets [damper] or [sensors]: each leaderboard replaces them "
              "with its own hardware (ideal: none of either; realistic: the 20 ms lag and MEMS sensors)",
              file=sys.stderr)
    out = check_out_dir(args.out, "--out")
    n_tune = sum(1 for n in names if controllers.tuning_space(n))
    per_board = (len(scen.train) + len(scen.heldout) + (len(names) - n_tune) * len(scen.train)
                 + n_tune * args.budget * len(scen.train) + len(names) * len(scen.heldout))
    t0 = time.perf_counter()
    boards = {}
    with executor(spec) as ex:
        def map_fn(fn, items):
            futs = [ex.submit(fn, x) for x in items]
            if isinstance(ex, SerialExecutor):
                list(ex.run_pending())
            return [f.result() for f in futs]

        bar = progress_bar("benchmark", per_board * len(labels), unit="run", count_failures=False)
        try:
            for label in labels:
                board = run_benchmark(names, scen, args.budget, out / label, plant_kind=args.plant, map_fn=map_fn,
                                      seed=args.seed, realism=realism(label), label=label,
                                      progress=bar.update)
                board["wall_time_s"] = time.perf_counter() - t0
                write_json(out / label / "leaderboard.json", board)
                write_text(out / label / "leaderboard.md", _markdown(board))
                benchmark_figures.pareto(board, out / label / "pareto.png")
                benchmark_figures.robustness(board, out / label / "robustness.png")
                boards[label] = board
        finally:
            bar.close()
    wall = time.perf_counter() - t0
    summary = {label: {n: {"heldout_mean": c["heldout_mean"], "train_score": c["train_score"],
                           "tuned_params": c["tuned_params"]} for n, c in b["controllers"].items()}
               for label, b in boards.items()}
    hardware = {label: b["realism"] for label, b in boards.items()}
    write_json(out / "benchmark.json", {"wall_time_s": wall, "leaderboards": summary, "hardware": hardware,
                                        "scenarios": scen.source, "budget": args.budget})
    if args.json:
        print(dumps({"wall_time_s": wall, "leaderboards": summary}))
        return 0
    for b in boards.values():
        print(_markdown(b).split("\n\nPer held-out")[0])
        print()
    print(f"Wrote {out}/<leaderboard>/leaderboard.json, leaderboard.md, pareto.png, robustness.png "
          f"in {wall:.0f} s ({sum(b['evaluations']['run'] for b in boards.values())} runs, "
          f"{sum(b['evaluations']['reused'] for b in boards.values())} reused from earlier runs).")
    return 0
