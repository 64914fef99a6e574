#!/usr/bin/env python
"""Speed benchmarks, printed side by side (add new ones to ``BENCHMARKS``).

    python scripts/bench.py [--config FILE] [--repeat N] [--json]

Each benchmark returns a dict of named numbers; ``--json`` prints all of them
as one JSON object on the last line.  Real-time factor = simulated time /
wall time; best of ``--repeat`` runs (the least disturbed by other load).

* ``prototype``: ``hoist_mj.sim.prototype.simulate`` over the scenario (default: the
  8 s uncontrolled run), including model build, recording and event detection;
* ``bare_physics``: ``mj_step(m, d, n)`` over the same number of physics steps
  on the same compiled model, no Python in the loop (``bare_physics_us_per_step``:
  its wall time per physics step, µs);
* ``prototype_loop``: the plant's per-tick ``advance()`` loop alone (no build,
  no post-processing): what a control loop pays for the physics;
* ``cosim``: the 8 s co-simulations (``hoist_mj.sim.loop.run``: observation,
  controller, damper model, actuation, recording) and the bare physics on the
  same compiled model, timed in interleaved rounds (best of ``--repeat``), so
  every ratio compares runs made under the same machine load:
  ``cosim_over_bare_physics`` (fuzzy skyhook, prototype, compiled engine; target
  <= 1.3, stretch 1.1), ``..._pid``, ``..._skyhook``, ``..._none`` (no damper: the
  same physics as the bare run, so the loop's own cost), ``..._realistic`` (fuzzy
  skyhook with the realistic leaderboard's hardware: the damper lag and the sensor
  chain of ``DamperDynamicsParams.realistic()`` / ``SensorParams.realistic()``),
  ``cosim_real_time_factor``
  (fuzzy, target >= 50), ``python_engine_over_bare_physics`` (the same fuzzy run
  on the Python engine), ``python_controller_over_bare_physics`` (the README's
  example controller, a Python groundhook: the Python engine) and
  ``analytic_cosim_real_time_factor`` (fuzzy skyhook on the analytic model,
  target >= 2000; ``..._pid``, ``..._skyhook`` for those laws); the ratios
  also as the median of the per-round ratios (``..._median_of_rounds``);
* ``first_run``: ``first_run_overhead_s``, a fresh process's first fuzzy run
  minus its second (kernel cache warm; best of three processes; target <= 1 s),
  and with ``--cold-cache`` once more with an empty kernel cache
  (``first_run_overhead_cold_s``: what compiling the kernels costs);
* ``recording``: the same run plus writing its rerun recording, against the run
  alone (``recording_overhead`` = added fraction, target <= 0.2);
* ``env``: the Gymnasium environment (``hoist_mj/SemiActive-v0``) over the same
  scenario, one step per control tick, against the bare physics per tick and the
  compiled loop per tick, in interleaved rounds: ``env_steps_per_s`` (the
  environment itself, its default engine: one compiled call per step; target >= 10 000),
  ``env_made_steps_per_s`` (through ``gymnasium.make``'s wrappers), ``env_over_bare_physics``,
  ``env_over_compiled_pid`` (a compiled law that also reads the acceleration, as
  every observation does; target <= 2), ``env_over_compiled_fuzzy``,
  ``env_realistic_steps_per_s`` (damper lag and sensor chain, compiled too), and
  ``policy_cosim_over_bare_physics`` (the shipped ideal policy on the compiled engine);
  where a step's time goes: ``env_compiled_call_us_per_step`` (the compiled call alone,
  ``CommandTicks.step``, over the same episode) and ``env_python_us_per_step`` (the rest:
  the Gymnasium API, the action's check, the info dict; a difference of two best-of times,
  so under load it can even come out negative); ``env_python_engine_steps_per_s``
  (``engine="python"``: the parts stepped in Python, as before the compiled step),
  ``env_python_engine_over_env``, ``env_analytic_steps_per_s`` (the analytic plant, whose tick costs
  little, so its split ``env_analytic_compiled_call_us_per_step`` / ``env_analytic_python_us_per_step``
  shows the Python side's cost per step best);
* ``training``: Stable-Baselines3 training throughput on the environment (the
  ``rl`` extra; skipped without it): ``training_ppo_steps_per_s``,
  ``training_sac_steps_per_s`` (one gradient step per environment step), one torch thread;
* ``fuzzy``: ``scripts/bench_fuzzy.py`` (fast evaluator vs scikit-fuzzy);
* ``sweep``: ``scripts/bench_sweep.py`` (cases per second, serial vs 2 workers);
* ``diagnose``: ``hoist-mj diagnose`` on a 500 m shaft recorded at 1 kHz (target: <= 10 s on one core),
  the diagnosis alone and the command's whole work (:func:`bench_diagnose`).
* ``dataset``: ``scripts/bench_dataset.py`` (samples per minute of the default dataset spec, 10 s segments,
  1 and 2 workers, the speed-up, and the time for 2000 samples here and 100 000 on 32 Dask workers).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable

import mujoco
import numpy as np

from hoist_mj.params import Config, load_config
from hoist_mj.sim import prototype


def _rounds(runs: dict[str, Callable[[], object]], repeat: int) -> dict[str, list[float]]:
    """Wall time (s) of every run in each of ``repeat`` interleaved rounds, after one warm-up call each (kernels,
    caches): each round sees the same machine load, so ratios of the same round compare like with like."""
    for fn in runs.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return times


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
            "bare_physics_real_time_factor": steps * m.opt.timestep / wall,
            "bare_physics_us_per_step": 1e6 * wall / steps}


def bench_prototype_loop(cfg: Config, repeat: int) -> dict:
    plant = prototype.Prototype(cfg)
    n = cfg.scenario.n_ticks

    def run() -> None:
        plant.reset()
        for _ in range(n):
            plant.advance()

    wall = _best(run, repeat)
    return {"prototype_loop_wall_s": wall, "prototype_loop_real_time_factor": cfg.scenario.duration / wall}


def readme_controller():
    """The README's example controller class (``<!-- readme-controller-example -->``): its imports and class only."""
    import ast
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = text.split("<!-- readme-controller-example -->", 1)[1]
    tree = ast.parse(re.search(r"```python\n(.*?)```", block, re.DOTALL).group(1))
    keep = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom, ast.ClassDef))]
    namespace: dict = {}
    exec(compile(ast.Module(keep, type_ignores=[]), "README.md", "exec"), namespace)  # noqa: S102
    first_class = next(node.name for node in keep if isinstance(node, ast.ClassDef))
    return namespace[first_class]


def bench_cosim(cfg: Config, repeat: int) -> dict:
    import dataclasses

    import controllers
    from hoist_mj import cosim
    from hoist_mj.model.damper_dynamics import DamperDynamicsParams
    from hoist_mj.model.sensors import SensorParams

    plant = cosim.make_plant(cfg, "prototype")
    analytic = cosim.make_plant(cfg, "analytic")
    m, d = plant.model, plant.data
    steps = cfg.scenario.n_ticks * cfg.scenario.substeps

    def bare() -> None:
        mujoco.mj_resetDataKeyframe(m, d, plant.key_id)
        mujoco.mj_step(m, d, steps)

    fuzzy = controllers.make("fuzzy_skyhook", cfg)
    # The realistic leaderboard's hardware: damper lag and the sensor chain (noise, bias, estimated velocities).
    real_cfg = cfg._replace(scenario=dataclasses.replace(
        cfg.scenario, damper=DamperDynamicsParams.realistic(), sensors=SensorParams.realistic()))
    real_plant = cosim.make_plant(real_cfg, "prototype")
    runs = {
        "bare": bare,
        "fuzzy": lambda: cosim.run(cfg, fuzzy, plant),
        "pid": lambda: cosim.run(cfg, controllers.make("pid", cfg), plant),
        "skyhook": lambda: cosim.run(cfg, controllers.make("skyhook", cfg), plant),
        # No damper: the same physics as the bare run, so this ratio is the loop's own cost.
        "none": lambda: cosim.run(cfg, controllers.make("none", cfg), plant),
        "realistic": lambda: cosim.run(real_cfg, fuzzy, real_plant),
        "python_engine": lambda: cosim.run(cfg, fuzzy, plant, engine="python"),
        "python_controller": lambda: cosim.run(cfg, readme_controller()(), plant),
        "analytic": lambda: cosim.run(cfg, fuzzy, analytic),
        "analytic_pid": lambda: cosim.run(cfg, controllers.make("pid", cfg), analytic),
        "analytic_skyhook": lambda: cosim.run(cfg, controllers.make("skyhook", cfg), analytic),
    }
    times = _rounds(runs, repeat)
    best = {name: min(ts) for name, ts in times.items()}

    def median_ratio(name: str) -> float:  # of the per-round ratios: robust to load drifting between rounds
        return float(np.median(np.array(times[name]) / np.array(times["bare"])))
    engines = {name: cosim.run(cfg, ctl, plant).meta["engine"]
               for name, ctl in (("fuzzy", fuzzy), ("python_controller", readme_controller()()))}
    assert engines == {"fuzzy": "compiled", "python_controller": "python"}, engines
    T, b = cfg.scenario.duration, best["bare"]
    return {"cosim_bare_physics_wall_s": b, "cosim_wall_s": best["fuzzy"], "cosim_real_time_factor": T / best["fuzzy"],
            "cosim_over_bare_physics": best["fuzzy"] / b, "cosim_over_bare_physics_pid": best["pid"] / b,
            "cosim_over_bare_physics_skyhook": best["skyhook"] / b,
            "cosim_over_bare_physics_none": best["none"] / b,
            "cosim_over_bare_physics_realistic": best["realistic"] / b,
            "python_engine_over_bare_physics": best["python_engine"] / b,
            "python_engine_real_time_factor": T / best["python_engine"],
            "python_controller_over_bare_physics": best["python_controller"] / b,
            "analytic_cosim_wall_s": best["analytic"], "analytic_cosim_real_time_factor": T / best["analytic"],
            "analytic_cosim_real_time_factor_pid": T / best["analytic_pid"],
            "analytic_cosim_real_time_factor_skyhook": T / best["analytic_skyhook"],
            **{f"{key}_median_of_rounds": median_ratio(name) for key, name in (
                ("cosim_over_bare_physics", "fuzzy"), ("cosim_over_bare_physics_pid", "pid"),
                ("cosim_over_bare_physics_skyhook", "skyhook"), ("cosim_over_bare_physics_none", "none"),
                ("cosim_over_bare_physics_realistic", "realistic"),
                ("python_controller_over_bare_physics", "python_controller"))}}


_FIRST_RUN_PROBE = """
import json, sys, time
t0 = time.perf_counter()
from hoist_mj import cosim
from hoist_mj.params import load_config
cfg = load_config(sys.argv[1] if len(sys.argv) > 1 else None)
t1 = time.perf_counter()
first = cosim.run(cfg, "fuzzy_skyhook")
t2 = time.perf_counter()
cosim.run(cfg, "fuzzy_skyhook")
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_s": t2 - t1, "second_s": t3 - t2, "engine": first.meta["engine"]}))
"""


def _first_run(config_path, env=None) -> dict:
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, **(env or {})}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(root), env.get("PYTHONPATH", "")) if p)
    args = [sys.executable, "-c", _FIRST_RUN_PROBE] + ([config_path] if config_path else [])
    out = subprocess.run(args, capture_output=True, text=True, env=env, check=True, timeout=1800)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["overhead_s"] = res["first_s"] - res["second_s"]
    return res


def bench_first_run(cfg: Config, repeat: int, config_path=None, cold: bool = False) -> dict:
    _first_run(config_path)  # the kernel cache is now warm
    warm = min((_first_run(config_path) for _ in range(3)), key=lambda r: r["overhead_s"])
    out = {"first_run_overhead_s": warm["overhead_s"], "first_run_s": warm["first_s"],
           "second_run_s": warm["second_s"], "first_run_import_s": warm["import_s"]}
    if cold:
        import tempfile

        with tempfile.TemporaryDirectory() as empty:  # numba looks in NUMBA_CACHE_DIR first
            res = _first_run(config_path, {"NUMBA_CACHE_DIR": empty})
        out["first_run_overhead_cold_s"] = res["overhead_s"]
    return out


def bench_recording(cfg: Config, repeat: int) -> dict:
    import tempfile

    import controllers
    from hoist_mj import cosim
    from hoist_mj.views.recording import write_recording

    plant = cosim.make_plant(cfg, "prototype")
    ctl = controllers.make("fuzzy_skyhook", cfg)
    with tempfile.TemporaryDirectory() as tmp:
        def run_and_record() -> None:
            write_recording({"fuzzy_skyhook": cosim.run(cfg, ctl, plant)}, cfg, f"{tmp}/run.rrd")

        # In interleaved rounds, so both see the same machine load (measured one after the other, as before, the
        # same code gave +25 % in one whole run and +65-70 % in two later ones; interleaved, three runs: +22-34 %).
        times = _rounds({"alone": lambda: cosim.run(cfg, ctl, plant), "recorded": run_and_record}, repeat)
    alone, recorded = min(times["alone"]), min(times["recorded"])
    return {"recording_run_wall_s": recorded, "recording_overhead": recorded / alone - 1.0,
            "recording_overhead_median_of_rounds": float(np.median(np.array(times["recorded"])
                                                                   / np.array(times["alone"])) - 1.0)}


def _script_module(name: str):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _bench_env(cfg: Config, made: bool = False, **kwargs):
    """An environment whose one episode is the bench scenario (a one-scenario file over ``cfg``; read at once);
    ``made``: through ``gymnasium.make`` and its wrappers."""
    import tempfile
    from pathlib import Path

    import gymnasium

    from hoist_mj.envs import SemiActiveEnv

    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "bench.toml"
        f.write_text("[train.bench]\n[heldout.bench_heldout]\n", encoding="utf-8")
        if made:
            return gymnasium.make("hoist_mj/SemiActive-v0", scenarios=f, config=cfg, **kwargs)
        return SemiActiveEnv(scenarios=f, config=cfg, **kwargs)


def _episode(env, action) -> int:
    env.reset(seed=0)
    n = 0
    while True:
        n += 1
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            return n


def bench_env(cfg: Config, repeat: int) -> dict:
    import controllers
    from hoist_mj import cosim

    raw = _bench_env(cfg)
    made = _bench_env(cfg, made=True)
    real = _bench_env(cfg, hardware="realistic")
    slow = _bench_env(cfg, engine="python")
    analytic = _bench_env(cfg, plant_kind="analytic")
    plant = cosim.make_plant(cfg, "prototype")
    m, d = plant.model, plant.data
    steps = cfg.scenario.n_ticks * cfg.scenario.substeps
    action = np.full(4, 0.5)

    def bare() -> None:
        mujoco.mj_resetDataKeyframe(m, d, plant.key_id)
        mujoco.mj_step(m, d, steps)

    def calls(env) -> int:  # the compiled call of each step alone (the episode's ticks, as env.step makes them)
        env.reset(seed=0)
        ticks = env._ep.ticks
        k = 0
        while ticks.step(k, action) == 0:
            k += 1
        return k + 1

    runs = {"bare": bare, "env": lambda: _episode(raw, action), "made": lambda: _episode(made, action),
            "realistic": lambda: _episode(real, action), "calls": lambda: calls(raw),
            "python": lambda: _episode(slow, action), "analytic": lambda: _episode(analytic, action),
            "analytic_calls": lambda: calls(analytic),
            "pid": lambda: cosim.run(cfg, controllers.make("pid", cfg), plant),
            "fuzzy": lambda: cosim.run(cfg, controllers.make("fuzzy_skyhook", cfg), plant)}
    try:
        policy = controllers.make("policy", cfg)
        runs["policy"] = lambda: cosim.run(cfg, policy, plant)
    except FileNotFoundError:
        policy = None
    times = _rounds(runs, repeat)  # the warm-up builds the kernels, baselines and plants
    best = {name: min(ts) for name, ts in times.items()}
    n = cfg.scenario.n_ticks + 1
    out = {"env_steps_per_s": n / best["env"], "env_made_steps_per_s": n / best["made"],
           "env_realistic_steps_per_s": n / best["realistic"],
           "env_us_per_step": 1e6 * best["env"] / n, "bare_physics_us_per_tick": 1e6 * best["bare"] / n,
           "env_over_bare_physics": best["env"] / best["bare"], "env_over_compiled_pid": best["env"] / best["pid"],
           "env_over_compiled_fuzzy": best["env"] / best["fuzzy"],
           "env_over_compiled_pid_median_of_rounds": float(np.median(np.array(times["env"]) / np.array(times["pid"]))),
           "env_compiled_call_us_per_step": 1e6 * best["calls"] / n,
           "env_python_us_per_step": 1e6 * (best["env"] - best["calls"]) / n,
           "env_python_engine_steps_per_s": n / best["python"],
           "env_python_engine_over_env": best["python"] / best["env"],
           "env_analytic_steps_per_s": n / best["analytic"],
           "env_analytic_compiled_call_us_per_step": 1e6 * best["analytic_calls"] / n,
           "env_analytic_python_us_per_step": 1e6 * (best["analytic"] - best["analytic_calls"]) / n}
    if policy is not None:
        out["policy_cosim_over_bare_physics"] = best["policy"] / best["bare"]
    return out


def bench_training(cfg: Config, repeat: int) -> dict:
    try:
        import torch
        from stable_baselines3 import PPO, SAC
    except ImportError:
        print("training: skipped (pip install -e '.[rl]' for stable-baselines3 and torch)")
        return {}
    torch.set_num_threads(1)
    env = _bench_env(cfg)
    out = {}
    for name, make, n in (("ppo", lambda: PPO("MlpPolicy", env, n_steps=2048, batch_size=256, seed=0,
                                             device="cpu", policy_kwargs={"net_arch": [64, 64]}), 4096),
                          ("sac", lambda: SAC("MlpPolicy", env, learning_starts=200, batch_size=256, seed=0,
                                              device="cpu", policy_kwargs={"net_arch": [64, 64]}), 1200)):
        model = make()
        t0 = time.perf_counter()
        model.learn(total_timesteps=n)
        out[f"training_{name}_steps_per_s"] = n / (time.perf_counter() - t0)
    return out


def bench_fuzzy(cfg: Config, repeat: int) -> dict:
    return _script_module("bench_fuzzy").measure()


def bench_sweep(cfg: Config, repeat: int) -> dict:
    return _script_module("bench_sweep").measure()


#: The diagnosis benchmark's shaft: 500 m of guide (validation shaft seed 500 drawn over that length), 1 kHz.
DIAGNOSE_LENGTH = 500.0
DIAGNOSE_SEED = 500


def bench_diagnose(cfg: Config, repeat: int) -> dict:
    """``hoist-mj diagnose`` on a 500 m shaft recorded at 1 kHz on the prototype (realistic chain, the plant off
    by 10 %; the record is made once and cached in out/diagnosis_cache): the diagnosis itself (channels, the
    plant's scale, the search, the refits, the joints; ``diagnose_wall_s``, target <= 10 s on one core) and the
    whole command's work (also each fault's peak without control, faults.toml, the re-simulation and its fit;
    ``diagnose_command_wall_s``), best of ``repeat``; the process uses one core (BLAS held to one thread)."""
    from pathlib import Path

    from threadpoolctl import threadpool_limits

    from hoist_mj.studies.diagnosis import diagnose
    from hoist_mj.studies.diagnosis.resimulate import faults_config, fit_report, record_heights, resimulate
    from hoist_mj.studies.diagnosis.severity import rate
    from hoist_mj.studies.diagnosis.shafts import ShaftSpec, draw_shaft
    from hoist_mj.studies.diagnosis.validation import shaft_record

    shaft = draw_shaft(DIAGNOSE_SEED, ShaftSpec(length=DIAGNOSE_LENGTH))
    cache = Path(__file__).resolve().parents[1] / "out" / "diagnosis_cache"
    rec, _ = shaft_record(shaft, cache)
    cfg = shaft.nominal
    found = {}

    def core() -> None:
        found["d"] = diagnose(rec, cfg)

    def command() -> None:
        d = diagnose(rec, cfg)
        heights = record_heights(rec, cfg)
        faults = rate(d.faults, cfg, heights, np.gradient(heights, rec.dt))
        fcfg, _, _ = faults_config(rec, cfg, faults, k_r=cfg.hoist.k_r / d.scale["r"])
        fit_report(rec, resimulate(rec, fcfg)[1])

    with threadpool_limits(limits=1):
        wall = _best(core, repeat)
        wall_cmd = _best(command, max(1, repeat // 2))
    return {"diagnose_shaft_m": DIAGNOSE_LENGTH, "diagnose_samples": rec.n, "diagnose_true_faults": len(shaft.faults),
            "diagnose_found_faults": len(found["d"].faults), "diagnose_wall_s": wall,
            "diagnose_command_wall_s": wall_cmd}
def bench_dataset(cfg: Config, repeat: int) -> dict:
    return _script_module("bench_dataset").measure()


BENCHMARKS: dict[str, Callable[[Config, int], dict]] = {
    "bare_physics": bench_bare_physics,
    "prototype": bench_prototype,
    "prototype_loop": bench_prototype_loop,
    "cosim": bench_cosim,
    "first_run": bench_first_run,
    "recording": bench_recording,
    "env": bench_env,
    "training": bench_training,
    "fuzzy": bench_fuzzy,
    "sweep": bench_sweep,
    "diagnose": bench_diagnose,
    "dataset": bench_dataset,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None, help="TOML configuration (default: built-in defaults)")
    ap.add_argument("--repeat", type=int, default=5, help="runs per benchmark, best kept (default: %(default)s)")
    ap.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    ap.add_argument("--only", metavar="A,B", help=f"run only these benchmarks ({', '.join(BENCHMARKS)})")
    ap.add_argument("--cold-cache", action="store_true",
                    help="first_run: also measure a first run with an empty kernel cache (compiles every kernel)")
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    results: dict = {"mujoco_version": mujoco.__version__, "python": platform.python_version(),
                     "duration_s": cfg.scenario.duration, "physics_timestep_s": cfg.scenario.physics_timestep}
    wanted = set(args.only.split(",")) if args.only else set(BENCHMARKS)
    wanted |= {"bare_physics", "prototype", "prototype_loop"}  # the reference every ratio needs
    for name, fn in BENCHMARKS.items():
        if name == "first_run" and name in wanted:
            results.update(fn(cfg, args.repeat, args.config, args.cold_cache))
        elif name in wanted:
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
