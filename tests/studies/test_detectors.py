"""hoist-mj detectors: matching and figures of merit by hand, the events against the simulated fault, the harness."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest
from dataset_testing import SMALL_SPEC, build_serial

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import default_config
from hoist_mj.model.faults import Step
from hoist_mj.model.params import Config
from hoist_mj.model.sensors import SensorParams
from hoist_mj.sim import loop
from hoist_mj.studies.dataset import record_channels
from hoist_mj.studies.dataset.load import as_record, records
from hoist_mj.studies.detectors import REGISTRY, board_markdown, check_faults, register, run_detectors, unregister
from hoist_mj.studies.detectors.base import MAIN_SIZE
from hoist_mj.studies.detectors.events import Prepared, candidates
from hoist_mj.studies.detectors.scoring import Tally, match

#: Ten short samples, every split but validation drawn (test and shift need samples to score).
DETECTOR_SPEC = (SMALL_SPEC.replace("n = 4", "n = 10").replace("train = 0.5", "train = 0.6")
                 .replace("validation = 0.25", "validation = 0.0").replace("test = 0.25", "test = 0.4")
                 .replace("shift = 0.25", "shift = 0.3"))


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    folder = tmp_path_factory.mktemp("detectors")
    _, res = build_serial(folder, DETECTOR_SPEC, "data")
    per = res.manifest["counts"]["per_split"]
    assert per["train"] and per["test"] and per["shift"], per
    return folder / "data"


def _truth(kind="step", side="A", position=10.0, end=None, size=0.01):
    return {"kind": kind, "side": side, "position": position, "end": position if end is None else end, "size": size}


def _pred(kind="step", side="A", position=10.0, **sizes):
    return {"kind": kind, "side": side, "position": position, **sizes}


# --------------------------------------------------------------------------- matching and scores, by hand
def test_a_prediction_matches_within_the_tolerance_of_the_faults_stretch():
    bump = _truth("bump", position=10.0, end=10.6)
    assert match([bump], [_pred(position=10.9)]) == [(0, 0)]  # inside end + 0.5 m
    assert match([bump], [_pred(position=11.2)]) == []        # beyond it
    assert match([bump], [_pred(position=9.6)]) == [(0, 0)]
    assert match([bump], [_pred(position=9.4)]) == []


def test_matching_is_one_to_one_and_minimises_the_total_position_error():
    # Greedy nearest-first would pair truth 0 with prediction 1 (0.1 m) and leave truth 1 unmatched.
    truths = [_truth(position=10.0), _truth(position=10.5)]
    preds = [_pred(position=9.7), _pred(position=10.1)]
    assert sorted(match(truths, preds)) == [(0, 0), (1, 1)]
    assert match([_truth(position=10.0)], [_pred(position=10.0), _pred(position=10.1)]) == [(0, 0)]


def test_the_figures_of_merit_by_hand():
    t = Tally()
    # Sample 1: two faults, one found with the right kind and side, 0.1 m off, size 0.012 against 0.010;
    # one found as a ramp on the wrong side, exact; one false alarm far away.
    t.add([_truth(position=10.0, size=0.010), _truth("step", "B", position=20.0, size=-0.005)],
          [_pred(position=10.1, height=0.012), _pred("ramp", "A", position=20.0, height=-0.005),
           _pred(position=40.0)], km=0.05)
    # Sample 2: a fault missed, no prediction.
    t.add([_truth("gap", position=5.0, end=5.02, size=0.02)], [], km=0.05)
    s = t.scores()
    assert (s["tp"], s["fp"], s["fn"]) == (2, 1, 1)
    assert s["precision"] == pytest.approx(2 / 3) and s["recall"] == pytest.approx(2 / 3)
    assert s["f1"] == pytest.approx(2 / 3)
    assert s["position_error_median_m"] == pytest.approx(0.05)  # errors 0.1 and 0
    assert s["size_error_median"] == pytest.approx(0.1)  # relative errors 0.2 and 0
    assert s["kind_accuracy"] == 0.5 and s["side_accuracy"] == 0.5
    assert s["false_alarms_per_km"] == pytest.approx(1 / 0.1)
    assert s["recall_per_kind"]["step"] == 1.0 and s["recall_per_kind"]["gap"] == 0.0
    assert s["recall_per_kind"]["bump"] is None
    assert s["confusion"]["step"]["ramp"] == 1 and s["confusion"]["gap"]["missed"] == 1
    assert s["confusion"]["false alarm"]["step"] == 1


def test_a_detector_that_says_nothing_has_no_precision_and_no_false_alarms():
    t = Tally()
    t.add([_truth()], [], km=1.0)
    s = t.scores()
    assert s["precision"] is None and s["recall"] == 0.0 and s["f1"] is None and s["false_alarms_per_km"] == 0.0


# --------------------------------------------------------------------------- answers checked
@pytest.mark.parametrize("out, needle", [
    ({"kind": "step"}, "returned dict"),
    (["step"], "fault 0 is str"),
    ([{"kind": "bumpy", "side": "A", "position": 1.0}], "kind = 'bumpy'"),
    ([{"kind": "step", "side": "C", "position": 1.0}], "side = 'C'"),
    ([{"kind": "step", "side": "A"}], "has no position"),
    ([{"kind": "step", "side": "A", "position": math.nan}], "position = nan m"),
    ([{"kind": "step", "side": "A", "position": 1.0, "heigth": 0.01}], "unknown key(s) 'heigth'"),
    ([{"kind": "step", "side": "A", "position": 1.0, "confidence": 1.5}], "confidence = 1.5"),
    ([{"kind": "step", "side": "A", "position": "12"}], "position = '12' m"),
])
def test_a_bad_answer_is_refused_naming_the_detector_and_the_sample(out, needle):
    with pytest.raises(ValueError, match="detector 'toy' on sample 7") as exc:
        check_faults(out, "toy", 7)
    assert needle in str(exc.value)


def test_a_good_answer_passes_as_floats():
    out = check_faults([{"kind": "gap", "side": "A|B", "position": 3, "width": 0.02, "confidence": 1}], "toy", 0)
    assert out == [{"kind": "gap", "side": "A|B", "position": 3.0, "width": 0.02, "confidence": 1.0}]


# --------------------------------------------------------------------------- events against the simulation
@pytest.mark.parametrize("seed", [1, 2])
def test_a_step_gives_a_paired_candidate_where_the_rollers_meet_it(seed):
    # Realistic sensors, as in every dataset (on a noise-free record the ringing after a jolt never falls
    # back below the threshold, and the two passes merge into one event: a limit of these detectors).
    sensors = SensorParams.realistic(seed=seed)
    cfg = default_config()
    fault = Step(side="B", position=20.0, height=0.006)
    scenario = dataclasses.replace(cfg.scenario, duration=3.0, faults=(fault,), sensors=sensors)
    config = Config(cfg.hoist, (fault,), scenario)
    rec = record_channels(loop.run(config, "passive_on"), config)
    record = as_record({"sample_id": 0, **rec}, config)
    cands = [c for c in candidates(Prepared(record), 8.0) if c.paired]
    assert len(cands) == 1
    # The upper roller's centre touches a step into it sqrt(2 R h) (4.2 cm) below the edge: the jolt starts
    # there; within 0.25 m (a 1 ms tick is 9 mm at 9 m/s, the high-pass smears the onset by a few ticks).
    assert abs(cands[0].position - 20.0) < 0.25


# --------------------------------------------------------------------------- the harness
def _oracle(folder):
    """A detector that answers the labels: every figure of merit must come out perfect."""
    labels = pd.read_parquet(folder / "labels.parquet")
    by_sample = {sid: g for sid, g in labels.groupby("sample_id")}

    def detect(record):
        g = by_sample.get(record.attrs["sample_id"])
        if g is None:
            return []
        return [{"kind": r.kind, "side": r.side, "position": r.position, MAIN_SIZE[r.kind]: r.size}
                for r in g.itertuples()]

    return detect


@pytest.mark.slow
def test_a_registered_toy_detector_joins_the_leaderboard_with_the_scores_it_earns(data):
    register("oracle", _oracle(data))
    register("silent", lambda record: [])
    try:
        board = run_detectors(data, names=["oracle", "silent", "threshold_peak"])
    finally:
        unregister("oracle")
        unregister("silent")
    assert "oracle" not in REGISTRY
    for split in ("test", "shift"):
        o = board["splits"][split]["detectors"]["oracle"]
        assert o["precision"] == o["recall"] == o["f1"] == 1.0
        assert o["position_error_median_m"] == 0.0 and o["size_error_median"] == 0.0
        assert o["kind_accuracy"] == o["side_accuracy"] == 1.0 and o["false_alarms_per_km"] == 0.0
        s = board["splits"][split]["detectors"]["silent"]
        assert s["recall"] == 0.0 and s["fn"] == o["tp"]
    text = board_markdown(board)
    assert "`oracle` | 1.000 | 1.000 | 1.000" in text


@pytest.mark.slow
def test_the_built_in_detectors_fit_and_score_reproducibly(data):
    a = run_detectors(data, splits=("test",))
    b = run_detectors(data, splits=("test",))
    for n in ("threshold_peak", "sklearn_classifier"):
        sa, sb = a["splits"]["test"]["detectors"][n], b["splits"]["test"]["detectors"][n]
        assert {k: v for k, v in sa.items()} == {k: v for k, v in sb.items()}
        assert sa["true_faults"] == sum(len(lab) for _, lab in records(data, ["test"]))


@pytest.mark.slow
def test_the_command_writes_the_boards_and_figures_with_a_users_detector(data, tmp_path, capsys):
    mine = tmp_path / "mine.py"
    mine.write_text("def detect(record):\n    return [{'kind': 'step', 'side': 'A', 'position': "
                    "float(record['position_m'].iloc[-1])}]\n")
    out = tmp_path / "out"
    assert main(["detectors", "--data", str(data), "--out", str(out), "--detectors", "threshold_peak",
                 "--detector", f"{mine}:detect"]) == 0
    text = capsys.readouterr().out
    assert "`detect`" in text and "`threshold_peak`" in text
    board = json.loads((out / "leaderboard.json").read_text())
    assert set(board["splits"]) == {"test", "shift"}
    assert set(board["splits"]["test"]["detectors"]) == {"threshold_peak", "detect"}
    for f in ("leaderboard.md", "confusion_test.png", "recall_vs_size_test.png", "confusion_shift.png",
              "recall_vs_size_shift.png"):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f


def test_a_detector_cannot_change_the_record_the_next_one_sees(data):
    seen = []

    def vandal(record):
        record["acc_top_m_s2"] = 0.0
        return []

    def witness(record):
        seen.append(float(np.abs(record["acc_top_m_s2"]).max()))
        return []

    run_detectors(data, names=[], extra={"vandal": vandal, "witness": witness}, splits=("test",))
    assert seen and min(seen) > 0
