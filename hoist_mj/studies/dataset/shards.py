"""The shards: what one worker computes (a block of samples run on the prototype) and the Parquet file it becomes.

Shard ``j`` holds samples ``j * shard_size`` to ``(j + 1) * shard_size - 1``
(fewer in the last), whatever the executor: which samples a shard holds and
the bytes it is written as depend on the spec, the seed and the code only.
A worker returns the shard's Parquet bytes; the driver alone writes files
(no shared file system needed on a cluster).

The file: one row per sample that ran (a sample whose run failed is listed
in the file's metadata, ``hoist_mj.failed``, with its error), columns in
:func:`schema` order -- ``sample_id``, ``split``, one column per sampled
parameter (``<section>_<key>``, SI), ``n_faults``, ``faults`` (a list of the
sample's labels), ``warnings`` (the run's contact losses, end-stop hits,
energy runaway, "" when none) and one list column per record channel
(:data:`hoist_mj.studies.dataset.record.RECORD_CHANNELS`; time and
position as float64, the sensor channels as float32, the precision of a
logged sensor; the current channels null for a sample without MR dampers,
as a record without current columns).  Zstandard-compressed, with page checksums (a flipped byte is
caught on read), and the dataset's fingerprint in the file's metadata
(``hoist_mj.fingerprint``): a shard is only ever reused by the same dataset.
"""

from __future__ import annotations

import io
import json
import math
import os
import socket
import time
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from hoist_mj.errors import ParameterError
from hoist_mj.interrupts import reraise_if_interrupted
from hoist_mj.io_safe import dumps
from hoist_mj.studies.dataset.draw import PARAMETER_SECTIONS, draw_sample, fault_label
from hoist_mj.studies.dataset.record import CHANNEL_UNITS, RECORD_CHANNELS, record_channels
from hoist_mj.studies.dataset.spec import SCHEMA, DatasetSpec

#: Channels kept in float64 (a time base and a height up to km, where float32's 7 digits are too few).
FLOAT64_CHANNELS = ("time_s", "position_m")
LABEL_FIELDS = (("kind", pa.string()), ("side", pa.string()), ("position", pa.float64()), ("end", pa.float64()),
                ("height", pa.float64()), ("length", pa.float64()), ("width", pa.float64()),
                ("amplitude", pa.float64()), ("size", pa.float64()))
FAULT_TYPE = pa.struct([pa.field(n, t) for n, t in LABEL_FIELDS])
META_FINGERPRINT = b"hoist_mj.fingerprint"
META_SHARD = b"hoist_mj.shard"
META_FAILED = b"hoist_mj.failed"
#: Zstandard at its default level: noisy sensor data compresses little whatever the level.
COMPRESSION = "zstd"


def parameter_columns() -> list[tuple[str, pa.DataType, str, str]]:
    """``(column, type, unit, doc)`` of every sampled parameter, in schema order (``sensors_seed`` last)."""
    cols = []
    for path, leaf in SCHEMA.items():
        if path[0] in PARAMETER_SECTIONS:
            typ = pa.string() if leaf.form == "choice" else pa.float64()
            cols.append(("_".join(path), typ, leaf.unit, leaf.doc))
    cols.append(("sensors_seed", pa.int64(), "-", "seed of the sensor noise (record and controller alike)"))
    return cols


def schema() -> pa.Schema:
    """The samples' Parquet schema, each field's unit and meaning in its metadata."""
    fields = [pa.field("sample_id", pa.int64(), metadata={"unit": "-", "doc": "sample index i: the sample is a "
                                                         "function of (seed, i)"}),
              pa.field("split", pa.string(), metadata={"unit": "-", "doc": "train, validation, test or shift"})]
    fields += [pa.field(n, t, metadata={"unit": u, "doc": d}) for n, t, u, d in parameter_columns()]
    fields += [pa.field("n_faults", pa.int32(), metadata={"unit": "-", "doc": "number of labelled faults"}),
               pa.field("faults", pa.list_(FAULT_TYPE), metadata={"unit": "m", "doc": "the labels: kind, side, "
                        "position (start), end, size fields (NaN where the kind has none), size (the main one)"}),
               pa.field("warnings", pa.string(), metadata={"unit": "-", "doc": "events of the run (contact lost, "
                        "end stop hit, energy runaway); empty when none"})]
    for ch in RECORD_CHANNELS:
        typ = pa.float64() if ch in FLOAT64_CHANNELS else pa.float32()
        fields.append(pa.field(ch, pa.list_(typ), metadata={"unit": CHANNEL_UNITS[ch], "doc": "record channel"}))
    return pa.schema(fields)


@dataclass(frozen=True)
class ShardTask:
    """Shard ``index`` (samples ``indices``) of the dataset ``fingerprint``, made by hoist-mj ``code``."""

    spec: DatasetSpec
    index: int
    indices: tuple
    fingerprint: str
    code: str


def run_sample(spec: DatasetSpec, i: int) -> tuple[dict, dict]:
    """Draw and run sample ``i`` on the prototype: its Parquet row and its run facts (engine, wall time)."""
    from hoist_mj import cosim
    from hoist_mj.studies.sweep.events import run_warnings, warning_text

    t0, c0 = time.perf_counter(), time.process_time()
    d = draw_sample(spec, i)
    res = cosim.run(d.config, d.controller, plant_kind="prototype")
    rec = record_channels(res, d.config)
    _check_channels(rec)
    row = {"sample_id": i, "split": d.split, **d.params, "n_faults": len(d.faults),
           "faults": [fault_label(f) for f in d.faults],
           "warnings": warning_text(run_warnings(res.meta.get("events"))), **rec}
    # CPU time besides wall time: on a shared machine the wall time counts the other work too.
    return row, {"engine": res.meta["engine"], "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


#: The largest magnitude a float32 channel holds.
FLOAT32_MAX = float(np.finfo(np.float32).max)


def _check_channels(rec: dict) -> None:
    """Refuse a record whose channels are not finite, or not finite once stored (float32 for the sensors).

    A sample is data only if its file holds what was measured: a sensor noise of 1e300 m/s^2 would be stored
    as inf, silently.  Raised as the sample's failure (the shard records it and goes on).
    """
    for name, v in rec.items():
        if v is None:
            continue
        a = np.asarray(v, dtype=np.float64)
        limit = math.inf if name in FLOAT64_CHANNELS else FLOAT32_MAX
        bad = np.flatnonzero(~np.isfinite(a) | (np.abs(a) > limit))
        if bad.size:
            k = int(bad[0])
            where = "" if math.isinf(limit) else f" (a float32 channel holds at most {limit:.3g})"
            raise ParameterError(f"record channel {name!r} = {a[k]:.6g} {CHANNEL_UNITS[name]} at tick {k}: allowed "
                                 f"finite values{where}; check the sample's [sensors] and plant")


def make_shard(task: ShardTask) -> dict:
    """Run a shard's samples; return its Parquet bytes, what failed and what the runs cost.

    A sample's own failure (a diverged run, a draw the model refuses) is
    recorded, not raised; a worker with other hoist-mj code refuses the task.
    """
    from hoist_mj.studies.sweep.cases import code_version

    if code_version() != task.code:
        raise RuntimeError(f"this worker runs hoist-mj code {code_version()}, the dataset was set up with "
                           f"{task.code}: install the same hoist-mj version on every worker")
    rows, failed, facts = [], [], []
    for i in task.indices:
        try:
            row, fact = run_sample(task.spec, i)
        except Exception as exc:  # one sample's failure is data: the shard goes on
            reraise_if_interrupted(exc)  # Ctrl-C, disguised by the call it landed in (a TypeError)
            failed.append({"sample_id": int(i), "error": f"{type(exc).__name__}: {exc}"})
            continue
        rows.append(row)
        facts.append(fact)
    data = shard_bytes(rows, task.fingerprint, task.index, failed)
    return {"index": task.index, "data": data, "samples": [r["sample_id"] for r in rows], "failed": failed,
            "facts": facts, "worker": f"{socket.gethostname()}:{os.getpid()}"}


def shard_bytes(rows: list[dict], fingerprint: str, index: int, failed: list[dict]) -> bytes:
    """The shard's Parquet file as bytes (the same rows give the same bytes)."""
    sch = schema()
    columns = []
    for f in sch:
        values = [r[f.name] for r in rows]
        if pa.types.is_list(f.type) and f.name != "faults":
            dtype = np.float64 if pa.types.is_float64(f.type.value_type) else np.float32
            columns.append(_list_array([None if v is None else np.asarray(v, dtype=dtype) for v in values], f.type))
        else:
            columns.append(pa.array(values, type=f.type))
    meta = {META_FINGERPRINT: fingerprint.encode(), META_SHARD: str(index).encode(),
            META_FAILED: dumps(failed, sort_keys=True).encode()}
    table = pa.Table.from_arrays(columns, schema=sch.with_metadata(meta))
    buf = io.BytesIO()
    floats = [f.name for f in sch if pa.types.is_list(f.type) and f.name != "faults"]
    pq.write_table(table, buf, compression=COMPRESSION, write_page_checksum=True, use_byte_stream_split=floats,
                   use_dictionary=["split", "warnings", "faults"] + [n for n, t, _, _ in parameter_columns()
                                                                      if t == pa.string()],
                   row_group_size=max(len(rows), 1))
    return buf.getvalue()


def _list_array(arrays: list[np.ndarray | None], typ: pa.ListType) -> pa.Array:
    """One list column from per-sample arrays; ``None`` (a channel the sample's record lacks) is a null."""
    offsets = np.zeros(len(arrays) + 1, dtype=np.int32)
    offsets[1:] = np.cumsum([0 if a is None else a.size for a in arrays])
    present = [a for a in arrays if a is not None]
    flat = np.concatenate(present) if present else np.zeros(0, dtype=typ.value_type.to_pandas_dtype())
    mask = None
    if len(present) < len(arrays):
        mask = pa.array([a is None for a in arrays], type=pa.bool_())
    return pa.ListArray.from_arrays(pa.array(offsets, type=pa.int32()), pa.array(flat, type=typ.value_type),
                                    mask=mask)


def shard_failed(path) -> list[dict]:
    """The failed samples a shard file lists (its metadata)."""
    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta.get(META_FAILED, b"[]"))


def check_shard(path, fingerprint: str, index: int, indices) -> str | None:
    """Why the shard file at ``path`` is not shard ``index`` of dataset ``fingerprint``, or None if it is.

    Reads the whole file with page checksums verified, so a truncated or
    corrupted shard is found, and checks that it holds exactly the samples it
    should (those that ran, plus those listed as failed).
    """
    try:
        sch = pq.read_schema(path)
        meta = sch.metadata or {}
        if meta.get(META_FINGERPRINT, b"").decode() != fingerprint:
            return f"made by another dataset (fingerprint {meta.get(META_FINGERPRINT, b'?').decode()})"
        if meta.get(META_SHARD, b"").decode() != str(index):
            return f"holds shard {meta.get(META_SHARD, b'?').decode()}, not {index}"
        table = pq.read_table(path, page_checksum_verification=True)
        ids = table.column("sample_id").to_pylist()
        failed = [f["sample_id"] for f in json.loads(meta.get(META_FAILED, b"[]"))]
    except (OSError, ValueError, pa.ArrowException, KeyError, UnicodeDecodeError) as exc:
        return f"unreadable ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no message'})"
    if sorted(ids + failed) != list(indices):
        return f"holds samples {ids[:3]}..., not {list(indices)[:3]}..."
    if table.schema.remove_metadata() != schema().remove_metadata():
        return "has another schema"
    return None
