"""Dataset generation rate: samples per minute of the default spec (10 s segments) on 1 and 2 workers.

    python scripts/bench_dataset.py [--samples N] [--rounds R]   # prints one JSON object

The samples are the default spec's (``examples/dataset.toml``: 10 s trip
segments on the MuJoCo prototype with the realistic sensor chain and damper
lag, its mix of controllers), the first ``N`` of seed 0, built through the
public path (:func:`hoist_mj.studies.dataset.build_dataset`, so the number
follows whatever engine ``cosim.run`` picks: it reports which).  Each executor
is started and warmed up (process spawn, imports, kernels) before the clock;
the two are timed in interleaved rounds and the best round of each kept
(this machine's load drifts; interleaving makes the ratio fair).

From the serial cost per sample it extrapolates: the default dataset (2000
samples) on the 2 workers measured here, and 100 000 samples on 32 Dask
workers, assuming each of the 32 keeps the per-worker rate measured with 2
here (the parallel efficiency of 2 workers; a cluster node with a core per
worker and no other load does better).  On a shared machine the wall time
per sample counts the other work too, so both are also given from the CPU
time per sample (``dataset_sample_cpu_s``, what an unshared core takes).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import tempfile
import time
from pathlib import Path

from hoist_mj.studies.dataset import build_dataset, load_spec
from hoist_mj.studies.sweep import ExecutorSpec, executor, warm_up

SPEC = Path(__file__).resolve().parents[1] / "examples" / "dataset.toml"
SAMPLES = 8
ROUNDS = 2
DEFAULT_N = 2000
CLUSTER = (100_000, 32)


def _spec(n: int):
    spec = load_spec(SPEC).with_overrides(n=n)
    return dataclasses.replace(spec, values={**spec.values, "shard_size": 1})  # even shares for 2 workers


def measure(samples: int = SAMPLES, rounds: int = ROUNDS) -> dict:
    spec = _spec(samples)
    # The machine's load (1-minute average of runnable processes) around the measurement: on a shared machine the
    # wall times below count the other work too.
    out: dict = {"dataset_loadavg_1min_start": os.getloadavg()[0], "dataset_cpus": os.cpu_count()}
    out.update({"dataset_spec": str(SPEC), "dataset_bench_samples": samples,
                "dataset_segment_s": spec.values["segment.duration"], "dataset_rounds": rounds})
    specs = {"1": ExecutorSpec(workers=1), "2": ExecutorSpec(workers=2)}
    best = {k: float("inf") for k in specs}
    engines: dict = {}
    cpu: list[float] = []
    with contextlib.ExitStack() as stack:
        pools = {}
        for k, es in specs.items():
            ex = stack.enter_context(executor(es))
            warm_up(ex, int(k))
            pools[k] = ex
        for _ in range(rounds):
            for k, es in specs.items():
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    res = build_dataset(spec, Path(tmp) / "d", es, show_progress=False, pool=pools[k])
                    best[k] = min(best[k], time.perf_counter() - t0)
                    engines = res.manifest["sessions"][-1]["engines"]
                    cpu.append(res.manifest["sessions"][-1]["sample_cpu_s_mean"])
                    if res.failed:
                        raise RuntimeError(f"benchmark sample failed: {res.failed[0]}")
    per_min = {k: 60.0 * samples / best[k] for k in specs}
    cost = best["1"] / samples  # s per sample on one worker
    efficiency = best["1"] / best["2"] / 2.0
    n_big, workers = CLUSTER
    out.update({"dataset_samples_per_min_1_worker": per_min["1"], "dataset_samples_per_min_2_workers": per_min["2"],
                "dataset_speedup_2_over_1": best["1"] / best["2"], "dataset_sample_cost_s": cost,
                "dataset_sample_cpu_s": min(cpu), "dataset_engines": engines,
                "dataset_default_2000_estimate_min": DEFAULT_N / per_min["2"],
                "dataset_100k_on_32_dask_workers_estimate_h": n_big * cost / (workers * efficiency) / 3600.0,
                # The same from the CPU time per sample: what 32 unshared cores would take at this efficiency.
                "dataset_100k_on_32_dask_workers_from_cpu_h": n_big * min(cpu) / (workers * efficiency) / 3600.0,
                "dataset_default_2000_on_2_idle_cores_from_cpu_min": DEFAULT_N * min(cpu) / (2 * efficiency) / 60.0,
                "dataset_loadavg_1min_end": os.getloadavg()[0]})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=SAMPLES)
    ap.add_argument("--rounds", type=int, default=ROUNDS)
    args = ap.parse_args(argv)
    print(json.dumps(measure(args.samples, args.rounds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
