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
#: Most seeds one ``--seeds`` run takes (each is a whole benchmark).
MAX_SEEDS = 50


def parse_seeds(text: str) -> list[int]:
    """``--seeds``: ``"0-4"``, ``"0,3,7"`` or both (``"0-2,7"``) -> the seeds in the order given.

    Refused with a :class:`ParameterError` naming the flag: anything but non-negative integers and
    ``a-b`` ranges with ``a <= b``, a seed above :data:`MAX_SEED`, a seed given twice, more than
    :data:`MAX_SEEDS` seeds (a range is counted before it is expanded).
    """
    allowed = (f"allowed a comma-separated list of seeds and ranges, e.g. 0-4 or 0,3,7: integers from 0 to "
               f"{MAX_SEED}, each once, at most {MAX_SEEDS}")
    where = f"--seeds {text!r} is invalid"
    parts = [p.strip() for p in str(text).split(",")]
    if not str(text).strip() or any(not p for p in parts):
        raise ParameterError(f"{where}: an empty seed; {allowed}")
    seeds: list[int] = []
    for part in parts:
        lo, sep, hi = part.partition("-")
        ends = [lo.strip(), hi.strip()] if sep else [lo.strip()]
        if not all(e.isdigit() and e.isascii() for e in ends):
            raise ParameterError(f"{where}: {part!r} is not a seed or a range a-b of seeds; {allowed}")
        a, b = int(ends[0]), int(ends[-1])
        if max(a, b) > MAX_SEED:
            raise ParameterError(f"{where}: {max(a, b)} is above {MAX_SEED}; {allowed}")
        if a > b:
            raise ParameterError(f"{where}: the range {part!r} runs backwards; {allowed}")
        if len(seeds) + (b - a + 1) > MAX_SEEDS:
            raise ParameterError(f"{where}: more than {MAX_SEEDS} seeds; {allowed}")
        seeds.extend(range(a, b + 1))
    twice = sorted({s for s in seeds if seeds.count(s) > 1})
    if twice:
        raise ParameterError(f"{where}: seed(s) {', '.join(map(str, twice))} given twice; {allowed}")
    return seeds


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
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the tuners (each law's is drawn from it and its name; default 0)")
    p.add_argument("--seeds", metavar="LIST",
                   help=f"run the benchmark once per seed, e.g. 0-4 or 0,3,7 (at most {MAX_SEEDS}), into "
                        "OUT/seed_<n>/, and aggregate the seeds into OUT/seeds.json, seeds.md, benchmark_seeds.png; "
                        "not with --seed")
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


def _seeds(args) -> list[int] | None:
    """The seeds of a multi-seed run (``None``: one run with ``--seed``, default 0); refused before any work."""
    if args.seeds is not None and args.seed is not None:
        raise ParameterError(f"--seed {args.seed} and --seeds {args.seeds!r} are mutually exclusive: allowed one "
                             "of them (--seeds runs the benchmark once per seed)")
    if args.seeds is not None:
        return parse_seeds(args.seeds)
    if args.seed is None:
        args.seed = 0
    if isinstance(args.seed, bool) or not 0 <= args.seed <= MAX_SEED:
        raise ParameterError(f"--seed {args.seed} is invalid: allowed an integer from 0 to {MAX_SEED}")
    return None


def cmd_benchmark(args) -> int:
    import controllers
    from hoist_mj.cli.common import controller_names, load_args_config
    from hoist_mj.cli.sweep_cmd import spec_from_args
    from hoist_mj.model.config_io import config_to_dict
    from hoist_mj.sim.plants import check_plant
    from hoist_mj.studies.benchmark import hardware_given, load_scenarios
    from hoist_mj.studies.sweep import SerialExecutor, executor

    if isinstance(args.budget, bool) or args.budget < 1:
        raise ParameterError(f"--budget {args.budget} is invalid: allowed an integer >= 1 (trials per controller)")
    labels = [s.strip() for s in args.leaderboards.split(",")]
    bad = [s for s in labels if s not in LEADERBOARDS]
    if bad or not labels:
        raise ParameterError(f"--leaderboards {args.leaderboards!r} is invalid: allowed a comma-separated list of "
                             f"{', '.join(LEADERBOARDS)}")
    check_plant(args.plant)
    names = controller_names(args.controllers, "--controllers") if args.controllers else list(controllers.NAMES)
    seeds = _seeds(args)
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
    runs = [(args.seed, out)] if seeds is None else [(s, out / f"seed_{s}") for s in seeds]
    results = {}
    with executor(spec) as ex:
        def map_fn(fn, items):
            futs = [ex.submit(fn, x) for x in items]
            if isinstance(ex, SerialExecutor):
                list(ex.run_pending())
            return [f.result() for f in futs]

        bar = progress_bar("benchmark", per_board * len(labels) * len(runs), unit="run", count_failures=False)
        try:
            for seed, folder in runs:
                if seeds is not None:
                    bar.set_description(f"benchmark seed {seed}")
                results[seed] = _one_seed(names, scen, args, labels, seed, folder, map_fn, bar.update)
        finally:
            bar.close()
    wall = time.perf_counter() - t0
    if seeds is None:
        return _report_one(results[args.seed], out, wall, args.json)
    return _report_seeds(results, seeds, out, wall, args)


def _one_seed(names, scen, args, labels, seed, out, map_fn, progress) -> dict:
    """One benchmark under tuner seed ``seed`` into ``out`` (a whole single-seed folder): its boards."""
    from hoist_mj.studies.benchmark import run_benchmark
    from hoist_mj.views import benchmark_figures

    t0 = time.perf_counter()
    boards = {}
    for label in labels:
        board = run_benchmark(names, scen, args.budget, out / label, plant_kind=args.plant, map_fn=map_fn,
                              seed=seed, realism=realism(label), label=label, progress=progress)
        board["seed"] = seed
        board["wall_time_s"] = time.perf_counter() - t0
        write_json(out / label / "leaderboard.json", board)
        write_text(out / label / "leaderboard.md", _markdown(board))
        benchmark_figures.pareto(board, out / label / "pareto.png")
        benchmark_figures.robustness(board, out / label / "robustness.png")
        boards[label] = board
    write_json(out / "benchmark.json", {"wall_time_s": time.perf_counter() - t0, "seed": seed,
                                        "leaderboards": _summary(boards),
                                        "hardware": {label: b["realism"] for label, b in boards.items()},
                                        "scenarios": scen.source, "budget": args.budget})
    return boards


def _summary(boards: dict) -> dict:
    return {label: {n: {"heldout_mean": c["heldout_mean"], "train_score": c["train_score"],
                        "tuned_params": c["tuned_params"]} for n, c in b["controllers"].items()}
            for label, b in boards.items()}


def _runs_text(boards_list) -> str:
    run = sum(b["evaluations"]["run"] for boards in boards_list for b in boards.values())
    reused = sum(b["evaluations"]["reused"] for boards in boards_list for b in boards.values())
    return f"{run} runs, {reused} reused from earlier runs"


def _report_one(boards: dict, out, wall: float, as_json: bool) -> int:
    if as_json:
        print(dumps({"wall_time_s": wall, "leaderboards": _summary(boards)}))
        return 0
    for b in boards.values():
        print(_markdown(b).split("\n\nPer held-out")[0])
        print()
    print(f"Wrote {out}/<leaderboard>/leaderboard.json, leaderboard.md, pareto.png, robustness.png "
          f"in {wall:.0f} s ({_runs_text([boards])}).")
    return 0


def _report_seeds(results: dict, seeds: list[int], out, wall: float, args) -> int:
    from hoist_mj.studies import benchmark_seeds
    from hoist_mj.views import benchmark_figures

    agg = benchmark_seeds.aggregate(results)
    agg.update({"budget": args.budget, "plant": args.plant, "wall_time_s": wall,
                "scenarios": next(iter(results[seeds[0]].values()))["scenarios"],
                "folders": {s: f"seed_{s}" for s in seeds}})
    moved = benchmark_seeds.untunable_differences(agg)
    write_json(out / "seeds.json", agg)
    write_text(out / "seeds.md", benchmark_seeds.markdown(agg, args.budget))
    benchmark_figures.seeds(agg, out / "benchmark_seeds.png")
    for where in moved:  # the seed seeds the tuners only: a law with nothing to tune cannot move
        print(f"hoist-mj benchmark: warning: {where} has nothing to tune but scores differently between seeds",
              file=sys.stderr)
    if args.json:
        print(dumps(agg))
        return 0
    print(benchmark_seeds.markdown(agg, args.budget))
    print(f"Wrote {out}/seed_<n>/ (one benchmark per seed), seeds.json, seeds.md, benchmark_seeds.png "
          f"in {wall:.0f} s ({_runs_text(results.values())}).")
    return 0
