"""hoist-mj detectors under attack: a folder that is not a dataset, broken user detectors, bad arguments."""

from __future__ import annotations

import json

import pytest
from dataset_testing import SMALL_SPEC, build_serial

from hoist_mj.cli.main import main

SPEC = (SMALL_SPEC.replace("n = 4", "n = 6").replace("train = 0.5", "train = 0.5")
        .replace("validation = 0.25", "validation = 0.0").replace("test = 0.25", "test = 0.5"))


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    folder = tmp_path_factory.mktemp("data")
    build_serial(folder, SPEC, "data")
    return folder / "data"


def _one_line(capsys, *needles):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hoist-mj detectors: error: "), err
    for n in needles:
        assert n in err, err
    return err


def _detectors(tmp_path, *argv):
    return main(["detectors", "--out", str(tmp_path / "out"), *argv])


@pytest.mark.parametrize("what", ["missing", "file", "empty folder", "running", "bad json", "missing shard"])
def test_data_that_is_not_a_complete_dataset_is_one_line(tmp_path, data, what, capsys):
    import shutil

    target = tmp_path / "d"
    needle = {"missing": "no such folder", "file": "is a file", "empty folder": "no dataset.json",
              "running": "not complete", "bad json": "unreadable", "missing shard": "is missing"}[what]
    if what == "file":
        target.write_text("x")
    elif what != "missing":
        shutil.copytree(data, target) if what != "empty folder" else target.mkdir()
    if what == "running":
        m = json.loads((target / "dataset.json").read_text())
        (target / "dataset.json").write_text(json.dumps({**m, "status": "running"}))
    elif what == "bad json":
        (target / "dataset.json").write_text("{")
    elif what == "missing shard":
        next((target / "samples").glob("part-*.parquet")).unlink()
    assert _detectors(tmp_path, "--data", str(target)) == 2
    _one_line(capsys, needle, str(target))


def test_a_user_detector_that_raises_is_one_line_naming_it_and_the_sample(tmp_path, data, capsys):
    mine = tmp_path / "mine.py"
    mine.write_text("def broken(record):\n    return 1 / 0\n")
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{mine}:broken") == 2
    _one_line(capsys, "detector 'broken' failed on sample", "ZeroDivisionError")


def test_a_user_detector_that_answers_garbage_is_one_line(tmp_path, data, capsys):
    mine = tmp_path / "mine.py"
    mine.write_text("def sloppy(record):\n    return [{'kind': 'step', 'side': 'left', 'position': 1.0}]\n")
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{mine}:sloppy") == 2
    _one_line(capsys, "detector 'sloppy' on sample", "side = 'left'")


def test_a_user_detector_whose_fit_fails_is_one_line(tmp_path, data, capsys):
    mine = tmp_path / "mine.py"
    mine.write_text("class Learner:\n    name = 'learner'\n    def fit(self, samples):\n        raise ValueError"
                    "('no data')\n    def __call__(self, record):\n        return []\nlearner = Learner()\n")
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{mine}:learner") == 2
    _one_line(capsys, "detector 'learner' failed to fit", "no data")


@pytest.mark.parametrize("ref, needle", [("nocolon", "allowed module:function"),
                                         ("no_such_module_xyz:f", "cannot import no_such_module_xyz"),
                                         ("json:no_such_function", "json has no 'no_such_function'"),
                                         ("missing.py:f", "no such file"),
                                         ("json:dumps_", "has no")])
def test_bad_detector_references_are_one_line(tmp_path, data, ref, needle, capsys):
    assert _detectors(tmp_path, "--data", str(data), "--detector", ref) == 2
    _one_line(capsys, needle)


def test_a_module_that_fails_to_import_is_one_line(tmp_path, data, capsys):
    mine = tmp_path / "bad.py"
    mine.write_text("import no_such_package_xyz\n")
    assert _detectors(tmp_path, "--data", str(data), "--detector", f"{mine}:f") == 2
    _one_line(capsys, "cannot import", "no_such_package_xyz")


def test_a_detector_that_is_not_callable_is_one_line(tmp_path, data, capsys):
    mine = tmp_path / "mine.py"
    mine.write_text("threshold = 3.0\n")
    assert _detectors(tmp_path, "--data", str(data), "--detector", f"{mine}:threshold") == 2
    _one_line(capsys, "detector 'threshold' = 3.0 is invalid")


@pytest.mark.parametrize("argv, needle", [(["--detectors", "nope"], "unknown detector 'nope'"),
                                          (["--splits", "test,tset"], "--splits 'tset' is invalid"),
                                          (["--detectors", ""], "no detector to score"),
                                          (["--config", "c.toml"], "not used by detectors")])
def test_bad_arguments_are_one_line(tmp_path, data, argv, needle, capsys):
    assert _detectors(tmp_path, "--data", str(data), *argv) == 2
    _one_line(capsys, needle)


def test_a_dataset_without_train_samples_cannot_fit_a_learning_detector(tmp_path, capsys):
    text = SPEC.replace("train = 0.5", "train = 0.0").replace("test = 0.5", "test = 1.0")
    build_serial(tmp_path, text, "d")
    assert _detectors(tmp_path, "--data", str(tmp_path / "d"), "--detectors", "sklearn_classifier") == 2
    _one_line(capsys, "has no train sample")


def test_a_split_without_samples_scores_as_empty_not_as_an_error(tmp_path, data, capsys):
    # The data's validation share is 0: scoring it gives a board with no faults, and says so in its counts.
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "threshold_peak", "--splits", "validation") == 0
    board = json.loads((tmp_path / "out" / "leaderboard.json").read_text())
    s = board["splits"]["validation"]["detectors"]["threshold_peak"]
    assert s["samples"] == 0 and s["true_faults"] == 0 and s["recall"] is None
