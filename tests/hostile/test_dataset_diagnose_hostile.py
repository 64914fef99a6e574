"""The diagnose detector on the records a hostile user hands it: no strokes, too short, no fault, NaN, no plant;
and ``hoist-mj detectors --limit`` given nonsense."""

from __future__ import annotations

import numpy as np
import pytest
from dataset_testing import build_serial, write_spec

from hoist_mj.cli.main import main
from hoist_mj.errors import ParameterError
from hoist_mj.studies.dataset import load_spec
from hoist_mj.studies.dataset.load import as_record, nominal_config, records
from hoist_mj.studies.dataset.shards import run_sample
from hoist_mj.studies.detectors import run_detectors
from hoist_mj.studies.detectors.base import check_faults
from hoist_mj.studies.detectors.registry import make

#: Two 3 s segments, one clear step each (10-15 mm), one without dampers and one semi-active.
STEPS = """\
n = 2
seed = 4
shard_size = 2
[segment]
duration = 3.0
start_height = [40.0, 80.0]
tail = 0.3
controller = { none = 1, fuzzy_skyhook = 1 }
[motion]
speed = [8.0, 10.0]
[faults]
count = 1
[faults.step]
weight = 1
height = [0.010, 0.015]
away = 0.0
[splits]
train = 0.0
validation = 0.0
test = 1.0
shift = 0.0
"""


@pytest.fixture(scope="module")
def steps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dsdiagh")
    build_serial(folder, STEPS)
    return folder / "out", list(records(folder / "out", ["test"]))


@pytest.mark.slow
def test_without_strokes_the_step_is_found_on_guide_a_or_b_with_its_guide_a_reading(steps):
    det = make("diagnose")
    for frame, (truth,) in steps[1]:
        bare = frame.drop(columns=[f"stroke_{i}_m" for i in range(1, 5)])
        bare.attrs = dict(frame.attrs)
        found = check_faults(det(bare), "diagnose", frame.attrs["sample_id"])
        near = [f for f in found if abs(f["position"] - truth["position"]) < 0.5]
        assert len(near) == 1, (truth, found)
        f = near[0]
        assert (f["kind"], f["side"]) == ("step", "A|B")
        # Guide A's reading: a step into B's rollers moves the centreline the other way (docs/diagnosis.md §1).
        reading = truth["height"] if truth["side"] == "A" else -truth["height"]
        # Issue 17's accelerations-only size target (10 %), with the plant +-10 % off: 15 %.
        assert abs(f["height"] - reading) <= 0.15 * abs(reading), (f, truth)
        assert abs(f["position"] - truth["position"]) <= 0.1
    assert det.skipped == []


def test_a_segment_shorter_than_the_shoe_spacing_gives_no_fault_and_says_why(steps):
    det = make("diagnose")
    frame, _ = steps[1][0]
    short = frame.iloc[:500].copy()  # 0.5 s at 8-10 m/s: 4-5 m of travel, under the 8 m between the shoe levels
    short.attrs = dict(frame.attrs)
    assert det(short) == []
    ((sid, why),) = det.skipped
    assert sid == frame.attrs["sample_id"] and "shoe spacing" in why


def test_a_stretch_shorter_than_the_widest_search_window_still_finds_its_step(steps):
    # Both shoe levels pass the step with 3 m to spare either side: ~5 m of guide diagnosed, under twice the widest
    # search scale (3.2 m).  diagnose raised a broadcasting ValueError here before the fix in diagnosis/detect.py.
    det = make("diagnose")
    for frame, (truth,) in steps[1]:
        hoist = frame.attrs["config"].hoist
        z = frame["position_m"].to_numpy()
        keep = (z >= truth["position"] - hoist.l_h2 - 3.0) & (z <= truth["position"] + hoist.l_h1 + 3.0)
        cut = frame[keep].reset_index(drop=True)
        cut.attrs = dict(frame.attrs)
        found = check_faults(det(cut), "diagnose", frame.attrs["sample_id"])
        near = [f for f in found if abs(f["position"] - truth["position"]) <= 0.05]
        assert [(f["kind"], f["side"]) for f in near] == [("step", truth["side"])], (truth, found)
    assert det.skipped == []


def test_a_record_without_faults_gives_no_false_alarm(tmp_path):
    spec = load_spec(write_spec(tmp_path, STEPS.replace("count = 1", "count = 0")))
    config = nominal_config({"spec": spec.as_dict()})
    det = make("diagnose")
    for i in range(2):
        row, _ = run_sample(spec, i)
        assert row["faults"] == []
        assert det(as_record(row, config)) == []
    assert det.skipped == []


def test_a_nan_cell_is_refused_naming_the_column_and_row(steps):
    frame, _ = steps[1][0]
    bad = frame.copy()
    bad.attrs = dict(frame.attrs)
    bad.loc[123, "acc_top_m_s2"] = np.nan
    with pytest.raises(ParameterError, match=r"'acc_top_m_s2' is nan at row 123: allowed finite numbers in m/s\^2"):
        make("diagnose")(bad)


def test_a_record_without_its_plant_or_an_acceleration_is_refused(steps):
    frame, _ = steps[1][0]
    bare = frame.copy()
    bare.attrs = {"sample_id": 7}
    with pytest.raises(ParameterError, match="sample 7: the record has no attrs\\['config'\\]"):
        make("diagnose")(bare)
    short = frame.drop(columns=["acc_bottom_m_s2"])
    short.attrs = dict(frame.attrs)
    with pytest.raises(ParameterError, match="record column 'acc_bottom_m_s2' is missing"):
        make("diagnose")(short)


def test_limit_scores_the_first_samples_of_each_split(steps):
    board = run_detectors(steps[0], ["diagnose"], splits=("test",), limit=1)
    split = board["splits"]["test"]
    assert (split["samples"], split["samples_in_split"], split["faults"]) == (1, 2, 1)
    assert board["detectors"]["diagnose"]["records"] == 1


@pytest.mark.parametrize("limit", ["0", "-3"])
def test_a_limit_below_one_is_one_line_and_exit_2(steps, tmp_path, capsys, limit):
    rc = main(["detectors", "--data", str(steps[0]), "--detectors", "diagnose", "--limit", limit,
               "--out", str(tmp_path / "d")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert f"--limit {limit}" in err[0] and "allowed a whole number of samples >= 1" in err[0]
