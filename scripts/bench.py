#!/usr/bin/env python
"""Speed benchmarks, printed side by side (add new ones to ``BENCHMARKS``).

    python scripts/bench.py [--config FILE] [--repeat N] [--json]

Each benchmark returns a dict of named numbers; ``--json`` prints all of them
as one JSON object on the last line.  Real-time factor = simulated time /
wall time; best of ``--repeat`` runs (the least disturbed by other load).

* ``prototype``: ``hoist_mj.prototype.simulate`` over the scenario (default: the
  8 s uncontrolled run), including model build, recording and event detection;
* ``bare_physics``: ``mj_step(m, d, n)`` over the same number of physics steps
  on the same compiled model, no Python in the loop;
* ``prototype_loop``: the plant's per-tick ``advance()`` loop alone (no build,
  no post-processing): what a control loop pays for the physics.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from typing import Callable

import mujoco

from hoist_mj import prototype
from hoist_mj.params import Config, load_config


def _best(fn: Callable[[], None], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_prototype(cfg: Config, repeat: int) -> dict:
    sc = cfg.scenario
    wall = _best(lambda: prototype.simulate(cfg), repeat)
    steps = sc.n_ticks * sc.substeps
    return {"prototype_wall_s": wall, "prototype_steps_per_s": steps / wall,
            "prototype_real_time_factor": sc.duration / wall}


def bench_bare_physics(cfg: Config, repeat: int) -> dict:
    plant = prototype.Prototype(cfg)
    m, d = plant.model, plant.data
    steps = cfg.scenario.n_ticks * cfg.scenario.substeps

    def run() -> None:
        mujoco.mj_resetDataKeyframe(m, d, plant.key_id)
        mujoco.mj_step(m, d, steps)

    wall = _best(run, repeat)
    return {"bare_physics_wall_s": wall, "bare_physics_steps_per_s": steps / wall,
            "bare_physics_real_time_factor": steps * m.opt.timestep / wall}


def bench_prototype_loop(cfg: Config, repeat: int) -> dict:
    plant = prototype.Prototype(cfg)
    n = cfg.scenario.n_ticks

    def run() -> None:
        plant.reset()
        for _ in range(n):
            plant.advance()

    wall = _best(run, repeat)
    return {"prototype_loop_wall_s": wall, "prototype_loop_real_time_factor": cfg.scenario.duration / wall}


BENCHMARKS: dict[str, Callable[[Config, int], dict]] = {
    "bare_physics": bench_bare_physics,
    "prototype": bench_prototype,
    "prototype_loop": bench_prototype_loop,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None, help="TOML configuration (default: built-in defaults)")
    ap.add_argument("--repeat", type=int, default=5, help="runs per benchmark, best kept (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    results: dict = {"mujoco_version": mujoco.__version__, "python": platform.python_version(),
                     "duration_s": cfg.scenario.duration, "physics_timestep_s": cfg.scenario.physics_timestep}
    for name, fn in BENCHMARKS.items():
        results.update(fn(cfg, args.repeat))
    results["prototype_over_bare_physics"] = (results["prototype_real_time_factor"]
                                              / results["bare_physics_real_time_factor"])
    results["prototype_loop_over_bare_physics"] = (results["prototype_loop_real_time_factor"]
                                                   / results["bare_physics_real_time_factor"])
    width = max(len(k) for k in results)
    for key, value in results.items():
        print(f"{key:<{width}}  {value:.4g}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
