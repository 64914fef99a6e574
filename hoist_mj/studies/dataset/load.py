"""Reading a dataset back: its manifest, and its samples split by split as records with their labels.

A **record** is what a detector is given: a ``pandas.DataFrame`` whose
columns are the record channels (:data:`.record.RECORD_CHANNELS`, float64,
SI), as ``pandas.read_csv`` gives for a record file (no ``current_*`` columns
for a sample without MR dampers, as such a record has none), with in ``attrs``:

* ``"sample_id"`` -- the sample;
* ``"config"`` -- the nominal plant (:class:`hoist_mj.model.params.Config`):
  the centre of every range of the dataset's spec, i.e. the plant a
  diagnosis is told it watches (the sample's own, drawn plant differs from it
  as a real hoist differs from its model), without faults.

Samples are read one shard at a time, so a split of any size streams in
bounded memory.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from hoist_mj.errors import InputFileError, ParameterError
from hoist_mj.studies.cache_key import file_sha256
from hoist_mj.studies.dataset.engine import MANIFEST
from hoist_mj.studies.dataset.record import RECORD_CHANNELS
from hoist_mj.studies.dataset.spec import ALL_SPLITS, FORMAT_VERSION

#: What a reader of ``dataset.json`` looks up (a hand-edited file lacking one is refused in one line).
MANIFEST_KEYS = ("fingerprint", "seed", "n", "hoist_mj_version", "spec", "counts", "shards")


def read_dataset_manifest(folder: str | Path) -> dict:
    """``dataset.json`` of a complete dataset, or a one-line error naming the folder and what is wrong."""
    folder = Path(folder)
    path = folder / MANIFEST
    if not folder.is_dir():
        raise InputFileError(f"--data {folder}: {'is a file' if folder.exists() else 'no such folder'}; allowed a "
                             "folder written by hoist-mj dataset")
    try:
        m = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputFileError(f"--data {folder}: no {MANIFEST}; allowed a folder written by hoist-mj dataset") from None
    except (OSError, ValueError) as exc:
        raise InputFileError(f"--data {folder}: {MANIFEST} is unreadable ({exc})") from None
    if not isinstance(m, dict) or m.get("status") != "complete":
        status = m.get("status") if isinstance(m, dict) else "?"
        raise ParameterError(f"--data {folder}: the dataset is not complete (status {status!r}): finish it with "
                             "hoist-mj dataset --resume")
    if m.get("format") != FORMAT_VERSION:
        # Format 1 logged other accelerations and 0 A for a sample without dampers: read as format 2, its records
        # would be scored as something they are not.
        raise ParameterError(f"--data {folder}: {MANIFEST} says format {m.get('format')!r}: this hoist-mj reads "
                             f"format {FORMAT_VERSION} (docs/datasets.md); rebuild it from its spec with hoist-mj "
                             "dataset --force")
    missing = [k for k in MANIFEST_KEYS if k not in m]
    if missing:
        raise InputFileError(f"--data {folder}: {MANIFEST} has no {missing[0]!r} ({len(missing)} key(s) missing): "
                             "allowed the file hoist-mj dataset wrote")
    return m


def nominal_config(manifest: dict):
    """The nominal plant of the dataset (the centre of its spec's ranges) as a Config without faults."""
    from hoist_mj.model.config_io import config_from_dict
    from hoist_mj.studies.dataset.spec import spec_from_dict

    spec = spec_from_dict(_spec_file_dict(manifest["spec"]), source="dataset.json")
    nom = spec.nominal()
    sections: dict = {"hoist": {}, "sensors": {}, "damper": {}}
    for key, value in nom.items():
        section, _, name = key.partition(".")
        if section in sections:
            sections[section][name] = value
    sc = {"speed": nom["motion.speed"], "duration": nom["segment.duration"], "profile": nom["motion.profile"],
          "acceleration": nom["motion.acceleration"], "travel": nom["motion.travel"],
          "start_height": nom["segment.start_height"]}
    return config_from_dict({**sections, "scenario": sc, "faults": []})


def _spec_file_dict(spec: dict) -> dict:
    """The manifest's normal-form spec back in the file's layout (the shift table as dotted keys)."""
    out = {k: v for k, v in spec.items() if k != "shift"}
    if spec.get("shift"):
        out["shift"] = dict(spec["shift"])
    return out


def shard_paths(folder: str | Path, manifest: dict) -> list[Path]:
    """The dataset's shard files in order, each checked to exist."""
    paths = [Path(folder) / s["file"] for s in manifest["shards"]]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise InputFileError(f"--data {folder}: shard {missing[0]} is missing ({len(missing)} of {len(paths)}); "
                             "rebuild with hoist-mj dataset --resume")
    return paths


def verify_shards(folder: str | Path, manifest: dict) -> list[Path]:
    """The shard files, each checked to exist and to hold the bytes ``dataset.json`` lists (its SHA-256).

    Reads every shard once: a shard truncated, edited or swapped for another since the build is found here,
    in one line, before any detector is fitted, not scored as if it were the dataset.
    """
    paths = shard_paths(folder, manifest)
    for path, entry in zip(paths, manifest["shards"]):
        try:
            digest = file_sha256(path)
        except OSError as exc:
            raise InputFileError(f"--data {folder}: shard {path} is unreadable ({exc.strerror or exc})") from None
        if digest != entry.get("sha256"):
            raise InputFileError(f"--data {folder}: shard {path} is not the one {MANIFEST} lists (its SHA-256 "
                                 "differs): truncated, edited or replaced since the build; remake it with "
                                 "hoist-mj dataset --resume")
    return paths


def iter_samples(folder: str | Path, splits=ALL_SPLITS, columns: list[str] | None = None,
                 manifest: dict | None = None) -> Iterator[dict]:
    """Rows (dicts) of the samples of ``splits``, shard by shard, in sample order."""
    for s in splits:
        if s not in ALL_SPLITS:
            raise ParameterError(f"split {s!r} is invalid: allowed one of {', '.join(ALL_SPLITS)}")
    manifest = manifest or read_dataset_manifest(folder)
    want = set(splits)
    for path in shard_paths(folder, manifest):
        try:
            table = pq.read_table(path, columns=columns, filters=[("split", "in", list(want))])
        except (OSError, ValueError, pa.ArrowException) as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputFileError(f"--data {folder}: shard {path} is unreadable ({first}); remake it with hoist-mj "
                                 "dataset --resume") from None
        yield from table.to_pylist()


def records(folder: str | Path, splits=ALL_SPLITS, manifest: dict | None = None) -> Iterator[tuple]:
    """``(record, labels)`` per sample of ``splits``: the record a detector sees and the true faults (dicts)."""
    manifest = manifest or read_dataset_manifest(folder)
    config = nominal_config(manifest)
    for row in iter_samples(folder, splits, columns=["sample_id", "split", "faults", *RECORD_CHANNELS],
                            manifest=manifest):
        yield as_record(row, config), row["faults"]


def as_record(row: dict, config) -> pd.DataFrame:
    """A sample's row as a record (see the module docstring)."""
    rec = pd.DataFrame({ch: np.asarray(row[ch], dtype=np.float64) for ch in RECORD_CHANNELS
                        if row.get(ch) is not None})
    rec.attrs["sample_id"] = int(row["sample_id"])
    rec.attrs["config"] = config
    return rec
