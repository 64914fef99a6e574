"""A small dataset spec and helpers shared by the dataset and detector tests (short segments: seconds per build)."""

from __future__ import annotations

import hashlib
from pathlib import Path

#: Four 1.5 s segments in two shards, every split drawn, steps and gaps (the Python engine: realistic sensors).
SMALL_SPEC = """\
n = 4
seed = 3
shard_size = 2
[segment]
duration = 1.5
start_height = [0.0, 20.0]
tail = 0.2
controller = { none = 1, passive_on = 1 }
[motion]
speed = [9.0, 11.0]
[faults]
count = [1, 2]
spacing = 0.5
[faults.step]
weight = 1
height = [0.004, 0.01]
away = 0.3
[faults.gap]
weight = 1
width = [0.01, 0.03]
[splits]
train = 0.5
validation = 0.25
test = 0.25
shift = 0.25
[shift]
"motion.speed" = [11.0, 12.0]
"""


def write_spec(folder: Path, text: str = SMALL_SPEC, name: str = "spec.toml") -> Path:
    path = Path(folder) / name
    path.write_text(text, encoding="utf-8")
    return path


def edit_spec(old: str, new: str, text: str = SMALL_SPEC) -> str:
    """``text`` with its first ``old`` replaced by ``new`` (``old`` must be there: a bad-spec case edits something)."""
    assert old in text, old
    return text.replace(old, new, 1)


def build_serial(folder: Path, text: str = SMALL_SPEC, out_name: str = "out"):
    """Write ``text`` as the spec in ``folder`` and build its dataset in ``folder / out_name`` on one worker,
    without a progress bar; return ``(spec, the build's DatasetResult)``."""
    from hoist_mj.studies.dataset import build_dataset, load_spec
    from hoist_mj.studies.sweep import ExecutorSpec

    spec = load_spec(write_spec(folder, text))
    return spec, build_dataset(spec, Path(folder) / out_name, ExecutorSpec(workers=1), show_progress=False)


def dataset_bytes(out: Path) -> dict[str, str]:
    """SHA-256 of every shard and of labels.parquet: what "the same dataset" means byte for byte."""
    files = sorted((Path(out) / "samples").glob("part-*.parquet")) + [Path(out) / "labels.parquet"]
    return {p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}
