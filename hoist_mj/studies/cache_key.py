"""The one cache-key rule: a key hashes every input of a run, the content of every file it reads included.

A sweep case (:class:`hoist_mj.studies.sweep.Case`) and a benchmark evaluation
(:class:`hoist_mj.studies.benchmark.Evaluation`) are reused from disk when
their key matches.  The key hashes the run's parameters (the config dict in
the TOML layout, the controller and its parameters, the plant), the source of
the simulation (:func:`code_version`) and the *bytes* of every file the config
names (a surveyed profile's CSV): editing a profile between two runs makes
another key, so a rerun or ``--resume`` cannot reuse a result computed from the
old survey.  A file's path alone is not its content.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import hoist_mj
from hoist_mj.errors import InputFileError


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of the simulation's source (``hoist_mj``, ``hoist_kernels``, ``controllers``; ``models``: the MJCF
    and the shipped policies' weights): part of every key.

    A result computed by other code is another result: ``resume`` must not
    reuse it, and a cluster worker with another install must not answer for
    this one (:func:`hoist_mj.studies.sweep.engine.run_case` refuses the case).
    """
    root = Path(hoist_mj.__file__).resolve().parent.parent
    h = hashlib.sha256()
    for folder, pattern in (("hoist_mj", "*.py"), ("hoist_kernels", "*.py"), ("controllers", "*.py"),
                            ("models", "*.xml"), ("models", "*.npz")):
        for p in sorted((root / folder).rglob(pattern)):
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


def files_read(config: dict, overrides: Iterable[tuple[str, Any]] = ()) -> list[str]:
    """The files a run of ``config`` (nested dict, TOML layout) reads, after dotted-key ``overrides``.

    Today: each fault table's ``file`` (a surveyed profile); a fault whose
    ``file`` an override replaces reads the override's file instead.
    """
    from hoist_mj.model.config_io import parse_override_key

    faults = config.get("faults")
    tables = [dict(t) for t in faults] if isinstance(faults, list) else []
    if isinstance(config.get("fault"), dict):
        tables.append(dict(config["fault"]))
    for key, value in overrides:
        section, index, name = parse_override_key(key)
        if section == "faults" and name == "file" and index is not None and index < len(tables):
            tables[index]["file"] = value
    return sorted({str(t["file"]) for t in tables if isinstance(t, dict) and isinstance(t.get("file"), str)})


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes, read in 1 MiB chunks (a dataset's shards are megabytes each)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def file_digests(paths: Iterable[str]) -> tuple[tuple[str, str], ...]:
    """``((path, SHA-256 of its bytes), ...)``; a file that cannot be read is an :class:`InputFileError`."""
    out = []
    for p in paths:
        try:
            out.append((p, file_sha256(p)))
        except OSError as exc:
            raise InputFileError(f"{p}: cannot read the file this run depends on: {exc.strerror or exc}") from None
    return tuple(out)


def canonical(obj: Any) -> str:
    """Canonical JSON text of ``obj`` (sorted keys, floats by ``repr``: two inputs that differ in any
    digit differ here), for hashing only; outputs use :func:`hoist_mj.io_safe.dumps`."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True, default=str)


def content_key(inputs: Any, files: tuple[tuple[str, str], ...]) -> str:
    """16 hex digits of SHA-256 over ``inputs`` (JSON-able; the caller puts :func:`code_version` in them,
    as the code that set the run up: a worker computes the same key) and the file digests."""
    text = canonical({"inputs": inputs, "files": [list(f) for f in files]})
    return hashlib.sha256(text.encode()).hexdigest()[:16]
