"""Sweep throughput: cases per second serially, on 2 local processes and on a 2-worker LocalCluster.

The cases are short prototype runs (no control, the paper's 8 s, a 12-point speed x step
grid), so the number measures the engine and the executors around realistic
work.  Each executor is started and warmed up (process spawn, imports) before
the clock starts: a sweep of hundreds of cases pays that once, and it is
reported separately (``startup_s``).  The executors are timed in interleaved
rounds and the best round of each is kept: this machine's speed drifts with
the host's load by up to 2x between runs, and interleaving makes the ratios
robust to that.  Target: 2 workers at least
1.7x serial on a 2-core machine.

    python scripts/bench_sweep.py          # prints one JSON object
    python scripts/bench_sweep.py --serial # serial throughput only: the sweep grid and a sensitivity study

``measure_serial()`` times, in this process, the 12-case grid and a small
one-at-a-time sensitivity study (3 parameters x 2 factors + the default: 7
cases, the study's own controller) on the serial executor, best of
``ROUNDS``: the numbers that show what the co-simulation engine itself is worth
to a study (cases per second before and after a change, on one core).
"""

from __future__ import annotations

import contextlib
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from hoist_mj.params import default_config, with_overrides
from hoist_mj.studies import sweep

DURATION = 8.0  # s of simulated time per case: the paper's run
# 12 cases: an even share for 2 workers.
GRID = {"scenario.speed": [7.0, 8.0, 9.0, 10.0], "fault.height": [0.01, 0.015, 0.02]}
ROUNDS = 3
TARGET_RATIO = 1.7


def _cases(plant_kind: str):
    base = with_overrides(default_config(), {"scenario.duration": DURATION})
    return sweep.make_cases(base, GRID, ["none"], plant_kind=plant_kind)


def _once(ex, spec, cases) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        res = sweep.run_sweep(cases, Path(tmp), spec, show_progress=False, pool=ex)
    bad = [r["error"] for r in res.records if r["status"] != "ok"]
    if bad:
        raise RuntimeError(f"benchmark case failed: {bad[0]}")
    return res.wall_time_s


def measure(plant_kind: str = "prototype", rounds: int = ROUNDS) -> dict:
    """Throughput of each executor (cases/s, best of ``rounds``) and the ratios to serial.

    The executors are all started (and warmed up) first, then timed in
    interleaved rounds, so a change in the machine's load hits all of them
    alike; the best round of each is the estimate least disturbed by other load.
    """
    cases = _cases(plant_kind)
    specs = {"serial": (sweep.ExecutorSpec(workers=1), 1), "processes_2": (sweep.ExecutorSpec(workers=2), 2),
             "dask_local_2": (sweep.ExecutorSpec(dask_local=2), 2)}
    out: dict = {"plant": plant_kind, "case_duration_s": DURATION, "cases": len(cases), "rounds": rounds}
    times: dict[str, list[float]] = {}
    with contextlib.ExitStack() as stack:
        pools = {}
        for name, (spec, n) in specs.items():
            t0 = time.perf_counter()
            try:
                ex = stack.enter_context(sweep.executor(spec))
            except ValueError as exc:  # dask.distributed not installed
                out[name] = {"error": str(exc)}
                continue
            sweep.warm_up(ex, n)
            pools[name] = (ex, spec)
            out[name] = {"startup_s": time.perf_counter() - t0}
        sweep.run_case(cases[0])  # the serial executor is this process: warm its imports too
        for _ in range(rounds):
            for name, (ex, spec) in pools.items():
                times.setdefault(name, []).append(_once(ex, spec, cases))
    for name, ts in times.items():
        out[name].update(seconds=ts, cases_per_s=len(cases) / min(ts),
                         cases_per_s_median=len(cases) / statistics.median(ts))
    for name in ("processes_2", "dask_local_2"):
        if "cases_per_s" in out.get(name, {}):
            out[f"ratio_{name}"] = out[name]["cases_per_s"] / out["serial"]["cases_per_s"]
            out[f"ratio_{name}_median"] = out[name]["cases_per_s_median"] / out["serial"]["cases_per_s_median"]
    out["target_ratio"] = TARGET_RATIO
    return out


SENSITIVITY_PARAMETERS = ("k_s", "c_s", "m_r")
SENSITIVITY_FACTORS = (0.75, 1.0, 1.25)


def measure_serial(plant_kind: str = "prototype", rounds: int = ROUNDS) -> dict:
    """Serial cases per second (best of ``rounds``) of the sweep grid and of a small sensitivity study."""
    from hoist_mj.studies import sensitivity

    base = with_overrides(default_config(), {"scenario.duration": DURATION})
    studies = {"sweep": _cases(plant_kind),
               "sensitivity": sensitivity.make_cases(base, list(SENSITIVITY_PARAMETERS), SENSITIVITY_FACTORS,
                                                     plant_kind)[0]}
    spec = sweep.ExecutorSpec(workers=1)
    sweep.run_case(studies["sweep"][0])  # imports, kernel cache
    out: dict = {"plant": plant_kind, "case_duration_s": DURATION}
    with sweep.executor(spec) as ex:
        best = {name: float("inf") for name in studies}
        for _ in range(rounds):
            for name, cases in studies.items():
                best[name] = min(best[name], _once(ex, spec, cases))
    for name, cases in studies.items():
        out[f"{name}_cases"] = len(cases)
        out[f"{name}_serial_cases_per_s"] = len(cases) / best[name]
    return out


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--serial"]
    fn = measure_serial if "--serial" in sys.argv[1:] else measure
    res = fn(args[0] if args else "prototype")
    print(json.dumps(res, indent=2))
