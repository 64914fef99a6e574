"""The model-based ``diagnose`` as a registered detector: dataset record -> Record -> diagnose -> detector schema."""

from __future__ import annotations

import pytest
from dataset_testing import build_serial

from hoist_mj.studies.dataset.load import records
from hoist_mj.studies.detectors import run_detectors
from hoist_mj.studies.detectors.base import check_faults
from hoist_mj.studies.detectors.diagnose import record_from_frame
from hoist_mj.studies.detectors.registry import REGISTRY, make

#: Three 3 s segments with one clear step each (8-15 mm): what a model-based diagnosis must find.
CLEAR_STEPS = """\
n = 3
seed = 2
shard_size = 3
[segment]
duration = 3.0
start_height = [40.0, 80.0]
tail = 0.3
controller = { none = 1, passive_on = 1, fuzzy_skyhook = 1 }
[motion]
speed = [8.0, 10.0]
[faults]
count = 1
[faults.step]
weight = 1
height = [0.008, 0.015]
away = 0.3
[splits]
train = 0.0
validation = 0.0
test = 1.0
shift = 0.0
"""


@pytest.fixture(scope="module")
def clear(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dsdiag")
    build_serial(folder, CLEAR_STEPS)
    return folder / "out"


def test_diagnose_is_registered():
    assert "diagnose" in REGISTRY
    assert make("diagnose").name == "diagnose"


def test_a_dataset_record_becomes_the_record_modules_record(clear):
    for frame, _ in records(clear, ["test"]):
        rec = record_from_frame(frame)
        assert rec.n == len(frame) and rec.has_strokes
        assert rec.has_currents == ("current_1_A" in frame.columns)  # absent without dampers
        assert rec.source == f"sample {frame.attrs['sample_id']}"


@pytest.mark.slow
def test_diagnose_finds_each_clear_step_with_its_side_position_and_height(clear):
    det = make("diagnose")
    seen = 0
    for frame, labels in records(clear, ["test"]):
        (truth,) = labels
        found = check_faults(det(frame), "diagnose", frame.attrs["sample_id"])  # the detector schema, checked
        near = [f for f in found if abs(f["position"] - truth["position"]) < 0.5]
        assert len(near) == 1, (truth, found)
        f = near[0]
        # Issue 17's targets with strokes, on the nominal plant (the sample's own plant is drawn +-10 % off it):
        # kind and side right, position within 5 cm (its 95th percentile), height within 10 % (twice the median).
        assert (f["kind"], f["side"]) == ("step", truth["side"])
        assert abs(f["position"] - truth["position"]) <= 0.05
        assert abs(f["height"] - truth["height"]) <= 0.10 * abs(truth["height"])
        assert 0.0 <= f["confidence"] <= 1.0
        assert len(found) == 1, found  # no false alarm on a 3 s segment with one fault
        seen += 1
    assert seen == 3
    assert det.skipped == []


@pytest.mark.slow
def test_the_benchmark_scores_diagnose_without_a_train_split(clear):
    # Nothing to fit: the diagnosis inverts the model (the learned detectors refuse a dataset without train).
    board = run_detectors(clear, ["diagnose"], splits=("test",))
    s = board["splits"]["test"]["detectors"]["diagnose"]
    assert s["recall"] == 1.0 and s["precision"] == 1.0 and s["kind_accuracy"] == 1.0
    assert board["detectors"]["diagnose"]["skipped"] == 0
    assert board["splits"]["test"]["faults"] == 3
