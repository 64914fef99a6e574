"""``hoist-mj dataset``: build a labelled guide-fault dataset from a spec, locally or on Dask, resumable.

Exit status: 0 when every sample ran, 1 when some failed (the dataset is
complete without them; ``dataset.json`` lists them), 2 on a user error (one
line), 130 on Ctrl-C (one line saying what was kept).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hoist_mj.cli.common import EXIT_INTERRUPTED
from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import dumps

#: Failed samples printed one per line on stderr; the rest are counted (all are in dataset.json).
MAX_FAILURE_LINES = 20


def add_dataset_arguments(p) -> None:
    """Arguments of ``hoist-mj dataset`` (the CLI adds --out and --json; --config does not apply)."""
    p.add_argument("--spec", required=True, metavar="FILE",
                   help="dataset spec (TOML): distributions of faults, plant, motion, sensors, controller "
                        "(see examples/dataset.toml)")
    p.add_argument("--n", type=int, metavar="N", help="number of samples (default: the spec's n)")
    p.add_argument("--seed", type=int, metavar="S", help="seed (default: the spec's seed); sample i depends on "
                                                        "(seed, i) only")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N",
                   help=f"local worker processes (default: all {os.cpu_count()} cores; 1 = serial, in process)")
    g.add_argument("--dask-local", type=int, metavar="N", help="start a dask.distributed LocalCluster of N workers")
    g.add_argument("--dask", metavar="ADDRESS", help="connect to a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--resume", action="store_true", help="keep the shards already in --out and make the missing ones")
    p.add_argument("--force", action="store_true", help="delete the dataset already in --out and build it again")


def cmd_dataset(args) -> int:
    from hoist_mj.studies.dataset import build_dataset, load_spec
    from hoist_mj.studies.dataset.engine import SAMPLES
    from hoist_mj.studies.sweep import ExecutorSpec

    if getattr(args, "config", None):
        raise ParameterError(f"--config {args.config}: not used by dataset; the spec's [hoist], [sensors] and "
                             "[damper] tables set the plant")
    spec = load_spec(args.spec).with_overrides(n=args.n, seed=args.seed)
    for w in spec.warnings:
        print(f"hoist-mj dataset: warning: {w}", file=sys.stderr)
    exec_spec = ExecutorSpec(workers=args.workers, dask_local=args.dask_local, dask_address=args.dask)
    out = Path(args.out)

    def notify(line: str) -> None:
        print(f"hoist-mj dataset: warning: {line}", file=sys.stderr)

    try:
        res = build_dataset(spec, out, exec_spec, resume=args.resume, force=args.force, show_progress=not args.json,
                            notify=notify)
    except KeyboardInterrupt:
        kept = len(list((out / SAMPLES).glob("part-*.parquet"))) if (out / SAMPLES).is_dir() else 0
        print(f"hoist-mj dataset: interrupted; {kept} finished shard(s) kept in {out / SAMPLES}; rerun the same "
              "command with --resume to finish", file=sys.stderr)
        return EXIT_INTERRUPTED
    m = res.manifest
    for f in res.failed[:MAX_FAILURE_LINES]:
        print(f"hoist-mj dataset: warning: sample {f['sample_id']} failed: {f['error']}", file=sys.stderr)
    if len(res.failed) > MAX_FAILURE_LINES:
        print(f"hoist-mj dataset: warning: ... and {len(res.failed) - MAX_FAILURE_LINES} more failed samples "
              "(dataset.json)", file=sys.stderr)
    status = 1 if res.failed else 0
    if args.json:
        print(dumps({k: m[k] for k in ("fingerprint", "n", "seed", "counts", "generation", "failed", "sessions")}))
        return status
    c = m["counts"]
    per = ", ".join(f"{s} {c['per_split'][s]}" for s in c["per_split"])
    print(f"Dataset of {c['samples']} samples ({per}), {c['faults']} faults, seed {m['seed']}, "
          f"fingerprint {m['fingerprint']}, on the MuJoCo prototype ({res.executor})")
    s = m["sessions"][-1]
    rate = f" ({s['samples_per_minute']:.1f} samples/min)" if s["samples_per_minute"] else ""
    print(f"  made {len(res.ran)} shard(s), kept {len(res.reused)} from an earlier run"
          + (f", remade {len(res.repaired)} broken" if res.repaired else "")
          + f"; {s['samples_run']} samples run in {s['wall_time_s']:.1f} s{rate}; {c['failed']} failed, "
          f"{c['samples_with_warnings']} with warnings")
    print(f"Wrote {out}/{SAMPLES}/part-*.parquet, {out}/labels.parquet, {out}/dataset.json, {out}/README.md")
    return status
