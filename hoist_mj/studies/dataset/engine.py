"""Building a dataset: every shard through an executor, written as it lands, resumable, then the labels and the card.

:func:`build_dataset` takes the output folder's lock (one driver per folder,
:func:`hoist_mj.studies.sweep.folder.locked`), looks at what the folder holds
(:func:`claim`), then runs the missing shards on the sweep's executors
(:mod:`hoist_mj.studies.sweep.executors`: in process, local processes, Dask)
and writes each one as it lands.  The folder:

* ``samples/part-NNNNN.parquet`` -- the shards (:mod:`.shards`), each written
  under a hidden temporary name and renamed once whole
  (:func:`hoist_mj.io_safe.atomic_path`): a name ``part-*.parquet`` is always a
  whole shard;
* ``labels.parquet`` -- one row per fault, written when every shard is there;
* ``dataset.json`` -- what the folder holds: ``"status": "running"`` while
  shards are made, ``"interrupted"`` after Ctrl-C or an error, ``"complete"``
  with the counts, the shards' hashes and the generation times;
* ``README.md`` -- the dataset card (:mod:`.card`).

Resume.  A folder holding any of this is refused unless ``resume`` (keep its
shards, make the missing ones) or ``force`` (delete them first).  ``resume``
refuses a folder of another dataset (another spec, seed, ``n`` or code: the
fingerprint differs) and keeps a shard only after reading it whole with its
page checksums and checking that it holds the samples it should; a shard
that fails is deleted, said so, and made again.  Since a shard depends on
``(spec, seed, code)`` only, a resumed dataset is the uninterrupted one, byte
for byte.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import datetime as _dt
import os
import re
import shutil
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

import hoist_mj
from hoist_mj import io_safe
from hoist_mj.deprecation import renamed_keywords
from hoist_mj.errors import OutputError, ParameterError
from hoist_mj.interrupts import ctrl_c_noted
from hoist_mj.progress import progress_bar
from hoist_mj.studies.cache_key import file_sha256
from hoist_mj.studies.dataset import shards as sh
from hoist_mj.studies.dataset.spec import ALL_SPLITS, FAULT_KINDS, FORMAT_VERSION, DatasetSpec
from hoist_mj.studies.sweep import folder
from hoist_mj.studies.sweep.cases import code_version
from hoist_mj.studies.sweep.executors import ExecutorSpec, SerialExecutor, executor, warm_up

SAMPLES = "samples"
LABELS = "labels.parquet"
MANIFEST = "dataset.json"
CARD = "README.md"
#: Bytes per record row on disk, measured on the default spec (zstd, byte-stream split): 2 float64 and 10
#: float32 channels (56 bytes raw) keep about 40 bytes; the disk check takes half the raw size, so it only
#: refuses what certainly does not fit.
DISK_BYTES_PER_TICK = 28
_SHARD = re.compile(r"part-(\d+)\.parquet")
_TEMPORARY = re.compile(r"\.(part-\d+)\.tmp(\d+)\.parquet")


def shard_plan(spec: DatasetSpec) -> list[tuple[int, tuple[int, ...]]]:
    """``(shard index, its sample indices)`` for every shard of the dataset."""
    n, size = spec.n, spec.shard_size
    return [(j, tuple(range(j * size, min((j + 1) * size, n)))) for j in range(-(-n // size))]


def shard_name(index: int, n_shards: int) -> str:
    """``part-00012.parquet`` (at least five digits, more when there are more shards)."""
    return f"part-{index:0{max(5, len(str(n_shards - 1)))}d}.parquet"


@dataclass
class DatasetResult:
    """What :func:`build_dataset` did."""

    out: Path
    manifest: dict
    ran: list[int] = field(default_factory=list)        # shards made in this call
    reused: list[int] = field(default_factory=list)     # shards kept from an earlier run
    repaired: list[str] = field(default_factory=list)   # shards found broken on resume (deleted, made again)
    wall_time_s: float = 0.0
    executor: str = ""

    @property
    def failed(self) -> list[dict]:
        return self.manifest.get("failed", [])


# --------------------------------------------------------------------------- the folder
def _files(out: Path) -> list[Path]:
    """Everything of a dataset in ``out`` (shards, labels, manifest, card)."""
    found = sorted(p for p in (out / SAMPLES).glob("part-*.parquet")) if (out / SAMPLES).is_dir() else []
    # The card is ours only beside a dataset.json: a README.md of the user's own is never touched.
    ours = (LABELS, MANIFEST, CARD) if (out / MANIFEST).is_file() else (LABELS,)
    return found + [out / n for n in ours if (out / n).is_file()]


def _remove_stale_temporaries(out: Path) -> None:
    samples = out / SAMPLES
    if not samples.is_dir():
        return
    for p in samples.iterdir():
        m = _TEMPORARY.fullmatch(p.name)
        if m:  # io_safe removes a temporary only when the process that wrote it is gone
            io_safe.remove_stale_temporaries(samples / f"{m.group(1)}.parquet")


def _read_manifest(out: Path) -> dict | None:
    import json

    try:
        doc = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def claim(out: Path, spec: DatasetSpec, fingerprint: str, *, resume: bool, force: bool,
          notify: Callable[[str], None]) -> tuple[dict[int, Path], list[str], dict | None]:
    """Check and tidy ``out`` for the dataset ``fingerprint``; return the shards to keep, the broken ones, the manifest.

    Call it holding the folder's lock.  Refuses (``OutputError``, nothing
    touched) a folder holding a dataset without ``resume`` or ``force``, and
    one holding another dataset with ``resume`` but not ``force``.
    """
    _remove_stale_temporaries(out)
    files = _files(out)
    manifest = _read_manifest(out)
    if not files:
        return {}, [], None
    if force and not resume:
        for p in files:
            p.unlink(missing_ok=True)
        return {}, [], None
    plan = dict(shard_plan(spec))
    n_shards = len(plan)
    names = {shard_name(j, n_shards): j for j in plan}
    other = manifest is not None and manifest.get("fingerprint") != fingerprint
    if not resume:
        if other:
            what = (f"a different dataset (its spec, seed, n or code differ: fingerprint "
                    f"{manifest.get('fingerprint')}, this one {fingerprint})")
            offer = "choose another --out, or rerun with --force to delete it and build this one"
        else:
            n_have = sum(1 for p in files if p.name in names)
            done = (manifest or {}).get("status") == "complete"
            what = (f"this dataset, finished ({n_have} of {n_shards} shards)" if done else
                    f"this dataset, interrupted ({n_have} of {n_shards} shards done)" if manifest else
                    f"{len(files)} dataset file(s) and no readable {MANIFEST}")
            offer = (f"rerun with --resume to {'reuse it (nothing is rerun)' if done else 'finish it'}, or with "
                     "--force to delete it and build it again")
        raise OutputError(f"{out} holds {what}: {offer}")
    if other and not force:
        raise OutputError(f"{out} holds a different dataset (its spec, seed, n or code differ: fingerprint "
                          f"{manifest.get('fingerprint')}, this one {fingerprint}); --resume continues only the same "
                          "dataset: choose another --out, or add --force to delete it and build this one")
    keep: dict[int, Path] = {}
    broken: list[str] = []
    for p in files:
        if p.parent.name != SAMPLES:
            continue
        j = names.get(p.name)
        why = "not a shard of this dataset's plan" if j is None else sh.check_shard(p, fingerprint, j, plan[j])
        if why is None:
            keep[j] = p
            continue
        if why.startswith("made by another dataset") and not force:
            raise OutputError(f"{p}: {why}, this one is {fingerprint}; --resume continues only the same dataset: "
                              "choose another --out, or add --force to delete what is not this dataset's")
        p.unlink(missing_ok=True)
        if not why.startswith("made by another dataset") and j is not None:
            broken.append(p.name)
            notify(f"{p}: {why}: deleted, it is made again")
    return keep, broken, (manifest if not other else None)


def check_disk(out: Path, spec: DatasetSpec, n_samples: int) -> None:
    """Refuse a build that certainly cannot fit on ``out``'s disk (an estimate from the record's size)."""
    from hoist_mj.model.params import Scenario

    ticks = int(round(spec.values["segment.duration"] / Scenario().control_period)) + 1  # the record's rows
    need = n_samples * ticks * DISK_BYTES_PER_TICK
    free = shutil.disk_usage(out).free
    if need > free:
        raise OutputError(f"{out}: the dataset needs at least {need / 1e9:.3g} GB ({n_samples:,} samples of "
                          f"{spec.values['segment.duration']:g} s), the disk has {free / 1e9:.3g} GB free: "
                          "free space, choose another --out or a smaller --n")


# --------------------------------------------------------------------------- the build
@renamed_keywords(progress="show_progress")
def build_dataset(spec: DatasetSpec, out: str | Path, exec_spec: ExecutorSpec | None = None, *,
                  resume: bool = False, force: bool = False, show_progress: bool = True,
                  notify: Callable[[str], None] | None = None,
                  on_executor: Callable[[cf.Executor], None] | None = None,
                  pool: cf.Executor | None = None, max_pool_restarts: int = 2) -> DatasetResult:
    """Build (or finish) the dataset ``spec`` describes in ``out``; return what was done.

    Parameters
    ----------
    spec : the checked spec, ``n`` and ``seed`` set (:meth:`DatasetSpec.with_overrides`).
    out : the output folder (created).
    exec_spec : where shards run (default: one local process per core).
    resume, force : what to do with a folder that already holds a dataset (module docstring).
    show_progress : draw a progress bar on stderr (a terminal only).
    notify : called with one line per repaired shard (default: ignored).
    on_executor : called with the executor once it is up (tests use it).
    pool : an executor already running (used as is, not shut down; ``exec_spec`` then only labels it).
    max_pool_restarts : a process pool whose worker died is restarted this many times for the lost shards.

    ``KeyboardInterrupt`` keeps every finished shard, marks ``dataset.json``
    interrupted and propagates; so does any error (a full disk: ``OutputError``).
    """
    if spec.n is None:
        raise ParameterError(f"{spec.source}: n is missing: allowed n = N (an integer >= 1) in the spec, or --n N")
    exec_spec = exec_spec or ExecutorSpec()
    notify = notify or (lambda line: None)
    out = io_safe.check_out_dir(out, "--out")
    samples = out / SAMPLES
    if samples.exists() and not samples.is_dir():
        raise OutputError(f"{samples} is a file: allowed a folder of shards")
    code = code_version()
    fingerprint = spec.fingerprint(code)
    with folder.locked(out, "dataset"):
        keep, broken, old = claim(out, spec, fingerprint, resume=resume, force=force, notify=notify)
        plan = shard_plan(spec)
        pending = [(j, idx) for j, idx in plan if j not in keep]
        check_disk(out, spec, sum(len(idx) for _, idx in pending))
        samples.mkdir(exist_ok=True)
        sessions = list((old or {}).get("sessions", []))
        manifest = _manifest_head(spec, fingerprint, code, exec_spec)
        manifest.update(status="running", shards_total=len(plan), shards_done=len(keep), sessions=sessions)
        io_safe.write_json(out / MANIFEST, manifest)
        result = DatasetResult(out, manifest, reused=sorted(keep), repaired=broken, executor=exec_spec.describe())
        t0 = time.perf_counter()
        started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        facts: list[dict] = []
        try:
            with ctrl_c_noted():
                _run_shards(spec, out, plan, pending, exec_spec, fingerprint, code, result, facts,
                            show_progress=show_progress, on_executor=on_executor, pool=pool,
                            max_pool_restarts=max_pool_restarts)
        except BaseException:
            with contextlib.suppress(Exception):
                io_safe.write_json(out / MANIFEST, {**manifest, "status": "interrupted",
                                                    "shards_done": len(_files_done(out, plan)),
                                                    "sessions": sessions + [_session(started, t0, result, facts)]})
            raise
        result.wall_time_s = time.perf_counter() - t0
        sessions.append(_session(started, t0, result, facts))
        result.manifest = finalise(out, spec, plan, {**manifest, "sessions": sessions})
    return result


def _files_done(out: Path, plan) -> list[Path]:
    n = len(plan)
    return [out / SAMPLES / shard_name(j, n) for j, _ in plan if (out / SAMPLES / shard_name(j, n)).is_file()]


def _manifest_head(spec: DatasetSpec, fingerprint: str, code: str, exec_spec: ExecutorSpec) -> dict:
    return {"dataset": "hoist-mj guide faults", "fingerprint": fingerprint, "hoist_mj_version": hoist_mj.__version__,
            "code": code, "format": FORMAT_VERSION,
            "n": spec.n, "seed": spec.seed, "shard_size": spec.shard_size, "spec": spec.as_dict(),
            "spec_file": spec.source, "plant": "prototype", "executor": exec_spec.describe()}


def _session(started: str, t0: float, result: DatasetResult, facts: list[dict]) -> dict:
    wall = time.perf_counter() - t0
    n = len(facts)
    return {"started": started, "wall_time_s": wall, "executor": result.executor, "shards_run": len(result.ran),
            "samples_run": n, "samples_per_minute": 60.0 * n / wall if wall > 0 and n else None,
            "sample_wall_s_mean": sum(f["wall_s"] for f in facts) / n if n else None,
            "sample_cpu_s_mean": sum(f["cpu_s"] for f in facts) / n if n else None,
            "engines": dict(Counter(f["engine"] for f in facts))}


def _run_shards(spec, out, plan, pending, exec_spec, fingerprint, code, result, facts, *, show_progress, on_executor,
                pool, max_pool_restarts) -> None:
    n_shards = len(plan)
    tasks = {j: sh.ShardTask(spec, j, idx, fingerprint, code) for j, idx in pending}
    bar = progress_bar(f"dataset ({exec_spec.describe()})", n_shards, n_shards - len(pending), enabled=show_progress,
                       unit="shard")

    def record(res: dict) -> None:
        path = out / SAMPLES / shard_name(res["index"], n_shards)
        io_safe.write_bytes(path, res["data"])  # on disk (fsync) before the name points at it
        result.ran.append(res["index"])
        facts.extend(res["facts"])
        bar.failed += len(res["failed"])
        bar.set_postfix_str(f"{bar.failed} failed samples", refresh=False)
        bar.update(1)

    todo = [j for j, _ in pending]
    restarts = 0
    try:
        while todo:
            lost: list[int] = []
            with (contextlib.nullcontext(pool) if pool is not None else executor(exec_spec)) as ex:
                if pool is None:
                    warm_up(ex, exec_spec.dask_local or exec_spec.workers or os.cpu_count() or 1)
                if on_executor is not None:
                    on_executor(ex)
                futs = {ex.submit(sh.make_shard, tasks[j]): j for j in todo}
                try:
                    done_iter = ex.run_pending() if isinstance(ex, SerialExecutor) else cf.as_completed(futs)
                    for fut in done_iter:
                        try:
                            res = fut.result()
                        except cf.process.BrokenProcessPool:
                            lost.append(futs[fut])
                            continue
                        except cf.CancelledError:
                            continue
                        record(res)
                except BaseException:
                    for f in futs:
                        f.cancel()
                    raise
            todo = sorted(lost)
            if lost:
                restarts += 1
                if restarts > max_pool_restarts or pool is not None:
                    raise OutputError(f"a worker process died {restarts} time(s) with shards in flight "
                                      f"({', '.join(map(str, todo[:5]))}): {out} keeps the finished shards; "
                                      "rerun with --resume")
    finally:
        bar.close()


# --------------------------------------------------------------------------- the end
def _label_table(rows: list[dict]) -> pa.Table:
    cols = {"sample_id": pa.int64(), "split": pa.string(), "fault_index": pa.int32(),
            **{n: t for n, t in sh.LABEL_FIELDS}}
    return pa.table({n: pa.array([r[n] for r in rows], type=t) for n, t in cols.items()})


def finalise(out: Path, spec: DatasetSpec, plan, manifest: dict) -> dict:
    """Write ``labels.parquet``, the complete ``dataset.json`` and the card from the shards on disk.

    Returns the complete manifest.
    """
    from hoist_mj.studies.dataset.card import write_card

    n_shards = len(plan)
    labels: list[dict] = []
    split_counts: Counter = Counter()
    kind_counts: dict[str, Counter] = {s: Counter() for s in ALL_SPLITS}
    failed: list[dict] = []
    warned = 0
    shard_list = []
    for j, _ in plan:
        path = out / SAMPLES / shard_name(j, n_shards)
        table = pq.read_table(path, columns=["sample_id", "split", "faults", "warnings"])
        failed += sh.shard_failed(path)
        for sid, split, faults, warn in zip(*(table.column(c).to_pylist() for c in
                                               ("sample_id", "split", "faults", "warnings"))):
            split_counts[split] += 1
            warned += bool(warn)
            for k, f in enumerate(faults):
                labels.append({"sample_id": sid, "split": split, "fault_index": k, **f})
                kind_counts[split][f["kind"]] += 1
        shard_list.append({"file": f"{SAMPLES}/{path.name}", "sha256": file_sha256(path), "samples": table.num_rows})
    with io_safe.atomic_path(out / LABELS) as tmp:
        pq.write_table(_label_table(labels), tmp, compression=sh.COMPRESSION)
    sessions = manifest.get("sessions", [])
    runs = [s for s in sessions if s.get("samples_run")]
    samples_run = sum(s["samples_run"] for s in runs)
    wall = sum(s["wall_time_s"] for s in runs)
    manifest = {**manifest, "status": "complete", "shards_done": n_shards,
                "counts": {"samples": sum(split_counts.values()), "per_split": {s: split_counts[s] for s in ALL_SPLITS},
                           "faults_per_kind_and_split": {s: {k: kind_counts[s][k] for k in FAULT_KINDS}
                                                         for s in ALL_SPLITS},
                           "faults": len(labels), "samples_with_warnings": warned, "failed": len(failed)},
                "failed": failed, "shards": shard_list, "labels": {"file": LABELS, "sha256": file_sha256(out / LABELS)},
                "generation": {"wall_time_s": wall, "samples_run": samples_run,
                               "samples_per_minute": 60.0 * samples_run / wall if wall > 0 and samples_run else None},
                "schema": schema_doc()}
    io_safe.write_json(out / MANIFEST, manifest)
    write_card(out / CARD, manifest)
    return manifest


def schema_doc() -> dict:
    """Per file, per column: type, unit, meaning (``dataset.json`` and the card)."""
    samples = {f.name: {"type": str(f.type), "unit": f.metadata[b"unit"].decode(), "doc": f.metadata[b"doc"].decode()}
               for f in sh.schema()}
    labels = {"sample_id": {"type": "int64", "unit": "-", "doc": "the sample (samples' sample_id)"},
              "split": {"type": "string", "unit": "-", "doc": "the sample's split"},
              "fault_index": {"type": "int32", "unit": "-", "doc": "index of the fault in the sample's faults list"},
              "kind": {"type": "string", "unit": "-", "doc": f"one of {', '.join(FAULT_KINDS)}"},
              "side": {"type": "string", "unit": "-", "doc": "guide A (-x) or B (+x)"},
              "position": {"type": "double", "unit": "m", "doc": "height up the shaft where the fault starts "
                           "(the [[faults]] position)"},
              "end": {"type": "double", "unit": "m", "doc": "height where it ends (position for a step)"},
              "height": {"type": "double", "unit": "m", "doc": "step, bump, ramp: offset into the rollers "
                         "(< 0 away from them); NaN for the other kinds"},
              "length": {"type": "double", "unit": "m", "doc": "bump, bend, ramp: length along the shaft"},
              "width": {"type": "double", "unit": "m", "doc": "gap: open length along the shaft"},
              "amplitude": {"type": "double", "unit": "m", "doc": "bend: largest offset into the rollers"},
              "size": {"type": "double", "unit": "m", "doc": "the kind's main size: height, width (gap) or "
                       "amplitude (bend)"}}
    return {"samples": samples, "labels": labels}


