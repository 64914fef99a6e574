"""The sweep's files: case records (``cases/<key>.json``), ``results.csv``, ``sweep.json``, all written atomically.

Floats are written with ``repr`` (the shortest text that reads back to the
same double), so a table read back compares exactly; an undefined number
(NaN, e.g. a settling time never reached) is an empty cell, and ``null`` in the
JSON records.

Every file goes through :mod:`hoist_mj.io_safe`, the project's one writer: whole
files under a temporary name, flushed and renamed (a reader sees the old file
or the whole new one), strict JSON; the streaming table grows by one ``write``
call per row (:class:`hoist_mj.io_safe.AppendStream`).  A temporary left by a
killed process is stale and :func:`stale_temporaries` finds it.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from hoist_mj import io_safe
from hoist_mj.studies.sweep.events import warning_text

#: Scalar metrics written as CSV columns (``summarize`` gives more; the JSON has all).
METRIC_COLUMNS = ("rms", "mean", "max", "impact_peak", "impact_peak_delay", "peak_to_peak_displacement",
                  "peak_to_peak_displacement_after_passage", "settling_time", "damper_energy",
                  "peak_damper_force", "peak_stroke", "chatter", "mean_current", "min_roller_force",
                  "contact_lost")
#: Filled in when the sweep is finalised, from the ``none`` case of the same grid point.
REDUCTION_COLUMNS = ("rms_reduction_pct", "mean_reduction_pct", "max_reduction_pct")
#: ``warning`` holds the run's events that make its status ``warning`` (:mod:`.events`).
TAIL_COLUMNS = ("status", "error", "warning", "wall_time_s", "key")
#: A record with one of these statuses is a finished case (``resume`` skips it).
STATUSES = ("ok", "warning", "failed")
RESULTS = "results.csv"
MANIFEST = "sweep.json"
CASES = "cases"


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        # The shortest string that reads back to the same double; undefined is empty, as a record's null.
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def columns(grid_keys: Sequence[str]) -> list[str]:
    """``results.csv`` header: one column per override key, the controller, metrics, reductions, status."""
    return [*grid_keys, "controller", *METRIC_COLUMNS, *REDUCTION_COLUMNS, *TAIL_COLUMNS]


def csv_row(rec: dict, grid_keys: Sequence[str], reduction: dict | None = None) -> list[str]:
    """One ``results.csv`` row of a case record (and its reductions, once known)."""
    ov = dict((k, v) for k, v in rec["overrides"])
    m = rec.get("metrics") or {}
    red = reduction or {}
    return ([_fmt(ov.get(k)) for k in grid_keys] + [rec["controller"]] + [_fmt(m.get(k)) for k in METRIC_COLUMNS]
            + [_fmt(red.get(k)) for k in REDUCTION_COLUMNS]
            + [rec["status"], rec["error"], warning_text(rec.get("warnings") or []), _fmt(rec["wall_time_s"]),
               rec["key"]])


def record_as_stored(rec: dict) -> dict:
    """``rec`` as its JSON file holds it (numpy unpacked, NaN as ``None``): a record read back from
    disk on ``resume`` and one just computed are then the same record."""
    return io_safe.jsonable(rec)


def write_json(path: Path, obj: Any) -> None:
    """``obj`` as indented strict JSON, atomically (:func:`hoist_mj.io_safe.write_json`)."""
    io_safe.write_json(path, obj, indent=1)


def table_bytes(header: list[str], rows: Iterable[list[str]]) -> bytes:
    """A whole CSV table as it is written to disk."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue().encode()


def write_csv(path: Path, header: list[str], rows: Iterable[list[str]]) -> str:
    """Write a whole table atomically; return its SHA-256 (hex), which ``sweep.json`` records."""
    data = table_bytes(header, rows)
    io_safe.write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


class RowAppender:
    """The streaming ``results.csv``: one whole CSV line per row (:class:`hoist_mj.io_safe.AppendStream`)."""

    def __init__(self, path: Path):
        self._stream = io_safe.AppendStream(path)

    def append(self, row: list[str]) -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(row)
        self._stream.append(buf.getvalue().encode())

    def close(self) -> None:
        self._stream.close()


def load_records(out: Path) -> dict[str, dict]:
    """Finished cases in ``out/cases`` by key (unreadable files, e.g. from a crash, are ignored)."""
    recs = {}
    folder = Path(out) / CASES
    if not folder.is_dir():
        return recs
    for p in sorted(folder.glob("*.json")):
        if p.name.startswith("."):
            continue  # a temporary (io_safe.temporary_name), not a record
        try:
            rec = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and rec.get("key") == p.stem and rec.get("status") in STATUSES:
            recs[p.stem] = rec
    return recs


def read_results(path: str | Path) -> list[dict[str, str]]:
    """``results.csv`` as a list of dicts of strings (numbers as written, for exact comparison)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def result_keys(out: Path) -> list[str]:
    """The case keys of the rows of ``out/results.csv`` (empty when there is none or it is unreadable)."""
    try:
        return [r["key"] for r in read_results(Path(out) / RESULTS) if r.get("key")]
    except (OSError, ValueError, KeyError, csv.Error):
        return []


def read_manifest(out: Path) -> dict | None:
    """``out/sweep.json``, or ``None`` when there is none or it is unreadable."""
    try:
        doc = json.loads((Path(out) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def stale_temporaries(out: Path) -> list[Path]:
    """Temporaries (:func:`hoist_mj.io_safe.temporary_name`) in ``out`` and ``out/cases``: left by a killed
    process (the caller holds the folder's lock, so no live writer owns them)."""
    return sorted(io_safe.temporaries_in(out) + io_safe.temporaries_in(Path(out) / CASES))


def update_manifest(out: Path, **fields: Any) -> dict:
    """Add ``fields`` to ``out/sweep.json`` (atomically) and return the new content."""
    doc = read_manifest(out) or {}
    doc.update(fields)
    write_json(Path(out) / MANIFEST, doc)
    return doc
