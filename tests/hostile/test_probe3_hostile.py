"""Probe 3: what a hostile new user found in ``hoist-mj detectors``, the dataset reader, the diagnose detector and
the dataset spec after the detector benchmark landed -- each defect's input and the outcome now asserted.

The data: SMALL_SPEC's 1.5 s segments, 8 samples in 4 shards (train, test and shift), built once per module on
one process.
"""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest
from dataset_testing import SMALL_SPEC, build_serial, dataset_bytes, write_spec
from dataset_testing import edit_spec as _edit

from hoist_mj.cli.main import main
from hoist_mj.errors import InputFileError, ParameterError
from hoist_mj.studies.dataset import build_dataset, load_spec
from hoist_mj.studies.dataset.load import records
from hoist_mj.studies.dataset.shards import run_sample
from hoist_mj.studies.detectors import run_detectors
from hoist_mj.studies.detectors.base import check_faults
from hoist_mj.studies.detectors.registry import make
from hoist_mj.studies.sweep import ExecutorSpec

SPEC = (SMALL_SPEC.replace("n = 4", "n = 8").replace("validation = 0.25", "validation = 0.0")
        .replace("test = 0.25", "test = 0.5"))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("probe3")
    spec, _ = build_serial(folder, SPEC, "data")
    return spec, folder / "data"


@pytest.fixture
def data(built):
    return built[1]


@pytest.fixture
def copy(tmp_path, built):
    """A copy of the dataset to damage."""
    target = tmp_path / "d"
    shutil.copytree(built[1], target)
    return target


def _one_line(capsys, *needles) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hoist-mj detectors: error: "), err
    for n in needles:
        assert n in err, err
    return err


def _detectors(tmp_path, *argv) -> int:
    return main(["detectors", "--out", str(tmp_path / "out"), *argv])


# --------------------------------------------------------------------------- arguments
@pytest.mark.parametrize("argv, needle", [
    # Was: an empty board written, exit 0.
    (["--splits", ""], "--splits: no split to score"),
    (["--splits", " , "], "--splits: no split to score"),
    # Was: test scored twice, the detector's record count doubled (8 records for 4 samples).
    (["--splits", "test,test"], "test given twice"),
    # Was: silently scored once.
    (["--detectors", "threshold_peak,threshold_peak"], "'threshold_peak' given twice"),
    # Were argparse's usage and "invalid int value" (three lines, no allowed range).
    (["--limit", "abc"], "--limit abc is invalid: allowed a whole number of samples >= 1"),
    (["--limit", "1e9"], "--limit 1e9 is invalid: allowed a whole number of samples >= 1"),
])
def test_bad_split_detector_and_limit_lists_are_one_line(tmp_path, data, argv, needle, capsys):
    assert _detectors(tmp_path, "--data", str(data), *argv) == 2
    _one_line(capsys, needle)
    assert not (tmp_path / "out" / "leaderboard.json").exists()


@pytest.mark.parametrize("text, ok", [(" 3 ", True), ("99999999999999999999", True), ("3.0", False), ("-0", False),
                                      ("", False)])
def test_limit_takes_whole_numbers_only_and_is_refused_before_out_is_made(tmp_path, data, text, ok, capsys):
    out = tmp_path / "out"
    rc = main(["detectors", "--data", str(data), "--out", str(out), "--detectors", "threshold_peak",
               "--splits", "test", "--limit", text])
    if ok:
        assert rc == 0 and (out / "leaderboard.json").exists()
    else:
        assert rc == 2 and not out.exists()
        _one_line(capsys, "allowed a whole number of samples >= 1")


@pytest.mark.parametrize("where", [".", "samples", "samples/../board"])
def test_an_out_folder_inside_the_dataset_is_refused_and_the_dataset_untouched(tmp_path, copy, where, capsys):
    # Was: the board and its figures written into the dataset; in samples/ they broke
    # pandas.read_parquet("DIR/samples"), the documented way to load it ("Could not read schema from ...png").
    before = sorted(p.relative_to(copy) for p in copy.rglob("*"))
    out = copy / where
    assert main(["detectors", "--data", str(copy), "--out", str(out), "--detectors", "threshold_peak"]) == 2
    _one_line(capsys, f"--out {out} is inside the dataset --data {copy}")
    assert sorted(p.relative_to(copy) for p in copy.rglob("*")) == before


def test_scoring_the_train_split_warns_that_it_is_not_held_out(tmp_path, data, capsys):
    # Was: a fitted detector scored on its own training data, with nothing saying so.
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "threshold_peak", "--splits", "train") == 0
    err = capsys.readouterr().err
    assert err.startswith("hoist-mj detectors: warning: --splits train: 'threshold_peak' fitted on the train split")
    board = json.loads((tmp_path / "out" / "leaderboard.json").read_text())
    assert len(board["warnings"]) == 1 and "not held out" in board["warnings"][0]
    assert "**Warning:** --splits train" in (tmp_path / "out" / "leaderboard.md").read_text()
    # A detector that learns nothing scores train as held-out data: no warning.
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "diagnose", "--splits", "train", "--limit",
                      "1") == 0
    assert "warning" not in capsys.readouterr().err


# --------------------------------------------------------------------------- the dataset read back
@pytest.mark.parametrize("fmt", [1, 3, None])
def test_a_dataset_of_another_format_is_refused(tmp_path, copy, fmt, capsys):
    # Was: read as format 2 whatever dataset.json said (format 1 logged 0 A for a sample without dampers, which
    # the diagnosis reads as dampers fitted).
    m = json.loads((copy / "dataset.json").read_text())
    if fmt is None:
        del m["format"]
    else:
        m["format"] = fmt
    (copy / "dataset.json").write_text(json.dumps(m))
    assert _detectors(tmp_path, "--data", str(copy), "--detectors", "threshold_peak") == 2
    _one_line(capsys, f"says format {fmt!r}: this hoist-mj reads format 2")


def test_a_hand_edited_manifest_without_a_key_is_one_line(tmp_path, copy, capsys):
    m = json.loads((copy / "dataset.json").read_text())
    del m["counts"]
    (copy / "dataset.json").write_text(json.dumps(m))
    assert _detectors(tmp_path, "--data", str(copy), "--detectors", "threshold_peak") == 2
    _one_line(capsys, "dataset.json has no 'counts'")


def _damage(shard, how: str, other=None) -> None:
    data = bytearray(shard.read_bytes())
    if how == "truncate":
        data = data[: len(data) // 2]
    elif how == "empty":
        data = bytearray()
    elif how == "flip a byte":
        data[len(data) // 3] ^= 0xFF
    elif how == "swap":
        data = bytearray(other.read_bytes())
    shard.write_bytes(bytes(data))


@pytest.mark.slow
@pytest.mark.parametrize("how", ["truncate", "empty", "flip a byte", "swap"])
def test_a_shard_edited_since_the_build_is_refused_before_any_fit_and_resume_remakes_it(tmp_path, built, copy, how,
                                                                                        capsys):
    # Was: truncated or empty, a traceback (diagnose alone) or "detector 'threshold_peak' failed to fit:
    # ArrowInvalid" (blaming the detector); a flipped byte or another shard's copy, scored as if it were the data.
    spec, clean = built
    shards = sorted((copy / "samples").glob("part-*.parquet"))
    _damage(shards[1], how, shards[0])
    for det in ("diagnose", "threshold_peak"):
        assert _detectors(tmp_path, "--data", str(copy), "--detectors", det) == 2
        _one_line(capsys, f"shard {shards[1]} is not the one dataset.json lists", "hoist-mj dataset --resume")
    # The remedy the line names works: --resume reads every shard and makes the damaged one again.
    build_dataset(spec, copy, ExecutorSpec(workers=1), resume=True, show_progress=False)
    assert dataset_bytes(copy) == dataset_bytes(clean)
    assert _detectors(tmp_path, "--data", str(copy), "--detectors", "threshold_peak", "--splits", "test") == 0


def test_a_shard_unreadable_under_a_reader_that_skips_the_hashes_is_one_line(copy):
    # records() itself (the library's reader, not run_detectors) met pyarrow's ArrowInvalid.
    shard = sorted((copy / "samples").glob("part-*.parquet"))[0]
    _damage(shard, "truncate")
    with pytest.raises(InputFileError, match=r"shard .*part-00000\.parquet is unreadable \(.*\); remake it"):
        list(records(copy, ["train", "validation", "test", "shift"]))


# --------------------------------------------------------------------------- the user's detectors
def _mine(tmp_path, text: str):
    path = tmp_path / "mine.py"
    path.write_text("import numpy as np\n" + text)
    return path


def test_numpy_scalars_in_a_detectors_answer_are_numbers(tmp_path, data, capsys):
    # Was: "position = np.float32(7.19) m: allowed a finite number" -- refused as not a number.
    mine = _mine(tmp_path, "def f(record):\n    z = record['position_m'].to_numpy()\n"
                 "    return [{'kind': 'step', 'side': 'A', 'position': np.float32(z[100]),"
                 " 'height': np.float64(0.005), 'confidence': np.float32(0.5)},"
                 " {'kind': 'gap', 'side': 'B', 'position': np.int64(round(z[0]))}]\n")
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{mine}:f") == 0
    board = json.loads((tmp_path / "out" / "leaderboard.json").read_text())
    assert board["splits"]["test"]["detectors"]["f"]["predicted"] == 2 * board["splits"]["test"]["samples"]
    out = check_faults([{"kind": "step", "side": "A", "position": np.float32(1.5), "height": np.int32(0)}], "f", 0)
    assert out == [{"kind": "step", "side": "A", "position": 1.5, "height": 0.0}]
    assert all(type(v) is float for v in (out[0]["position"], out[0]["height"]))  # plain floats in the board
    with pytest.raises(ParameterError, match="position = np.True_ m: allowed a finite number"):
        check_faults([{"kind": "step", "side": "A", "position": np.True_}], "f", 0)
    with pytest.raises(ParameterError, match="position = np.float32\\(nan\\) m"):
        check_faults([{"kind": "step", "side": "A", "position": np.float32("nan")}], "f", 0)


@pytest.mark.slow
def test_a_detector_class_from_the_command_line_is_a_factory_as_register_takes_it(tmp_path, data, capsys):
    # Was: "detector 'Learner' failed on sample 4: TypeError: Learner() takes no arguments" -- the class was
    # called with the record instead of being made once.
    mine = _mine(tmp_path, "class Learner:\n    def fit(self, samples):\n        self.n = sum(1 for _ in samples)\n"
                 "        return self\n    def __call__(self, record):\n        assert self.n > 0\n        return []\n"
                 "class Needy:\n    def __init__(self, k):\n        pass\n")
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{mine}:Learner") == 0
    board = json.loads((tmp_path / "out" / "leaderboard.json").read_text())
    assert board["detectors"]["Learner"]["records"] == sum(board["splits"][s]["samples"] for s in ("test", "shift"))
    capsys.readouterr()
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{mine}:Needy") == 2
    _one_line(capsys, "detector 'Needy': the class Needy cannot be made with no arguments", "TypeError")


def test_two_detectors_of_one_name_are_refused_not_one_dropped(tmp_path, data, capsys):
    # Was: --detector a.py:detect --detector b.py:detect scored b's alone, under the name both share.
    for name, answer in (("a", "[]"), ("b", "[{'kind': 'step', 'side': 'A', 'position': 1.0}]")):
        (tmp_path / f"{name}.py").write_text(f"def detect(record):\n    return {answer}\n")
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{tmp_path / 'a.py'}:detect",
                      "--detector", f"{tmp_path / 'b.py'}:detect") == 2
    _one_line(capsys, "a detector named 'detect' is already given")


@pytest.mark.parametrize("where", ["call", "fit"])
def test_a_detector_that_calls_exit_is_one_line_not_a_silent_exit(tmp_path, data, where, capsys):
    # Was: the command exited with the detector's code (3), no message, no board.
    body = ("def fit(self, samples):\n        raise SystemExit(3)\n    " if where == "fit" else "") + \
        "def __call__(self, record):\n        raise SystemExit(3)\n"
    mine = _mine(tmp_path, f"class Quitter:\n    name = 'quitter'\n    {body}quitter = Quitter()\n")
    assert _detectors(tmp_path, "--data", str(data), "--detectors", "", "--detector", f"{mine}:quitter") == 2
    _one_line(capsys, "detector 'quitter' failed " + ("to fit" if where == "fit" else "on sample"),
              "it called exit(3)")


@pytest.mark.slow
def test_a_detector_that_vandalises_its_record_changes_nobody_elses_scores(tmp_path, data):
    # Checked, not a defect: each detector gets its own deep copy of the record.
    mine = _mine(tmp_path, "def vandal(record):\n    record['acc_top_m_s2'] *= 0\n"
                 "    del record['time_s']\n    record.attrs['config'] = None\n"
                 "    return []\n")
    alone = run_detectors(data, ["threshold_peak", "diagnose"], splits=("test",))
    from hoist_mj.studies.detectors.registry import load_user_detector

    together = run_detectors(data, ["threshold_peak", "diagnose"], dict([load_user_detector(f"{mine}:vandal")]),
                             splits=("test",))
    for n in ("threshold_peak", "diagnose"):
        a, b = alone["splits"]["test"]["detectors"][n], together["splits"]["test"]["detectors"][n]
        assert {k: a[k] for k in ("tp", "fp", "fn", "position_error_median_m")} == \
            {k: b[k] for k in ("tp", "fp", "fn", "position_error_median_m")}


# --------------------------------------------------------------------------- the diagnose detector
def test_diagnose_refuses_a_record_without_position_or_with_a_column_of_text(data):
    # Was: without position_m, no fault and no reason (the nominal plant's hoisting cycle stood in for the
    # sample's drawn speed and start height); a text column, a bare ValueError.
    frame, _ = next(iter(records(data, ["train", "validation", "test", "shift"])))
    bare = frame.drop(columns=["position_m"])
    bare.attrs = dict(frame.attrs)
    with pytest.raises(ParameterError, match="record column 'position_m' is missing"):
        make("diagnose")(bare)
    text = frame.copy()
    text.attrs = dict(frame.attrs)
    text["acc_top_m_s2"] = "x"
    with pytest.raises(ParameterError, match="record column 'acc_top_m_s2' is not numeric .*allowed numbers in m/s"):
        make("diagnose")(text)


# --------------------------------------------------------------------------- the dataset spec


BAD_SPECS = {
    # Was: "unknown section [segment] (did you mean 'segment'?)".
    "a misspelt key whose value is a table": (_edit("controller =", "controler ="),
                                              "unknown key 'controler' in [segment] (did you mean 'controller'?)"),
    "a misspelt key in a fault kind, a table": (_edit("away = 0.3", "awy = { a = 1 }"),
                                                "unknown key 'awy' in [faults.step]"),
    # Was: accepted; the sum overflowed (RuntimeWarnings) and the draw could only give the last name.
    "choice weights summing to inf": (_edit("{ none = 1, passive_on = 1 }", "{ none = 1e308, passive_on = 1e308 }"),
                                      "the weights sum to inf"),
    "kind weights summing to inf": (_edit("weight = 1\nheight", "weight = 1e308\nheight").replace(
        "weight = 1\nwidth", "weight = 1e308\nwidth"), "the fault kind weights sum to inf"),
    # Was: accepted; every sample then failed (exit 1, a complete dataset of 0 samples).
    "a stroke filter above the tick's Nyquist frequency": (
        _edit("[faults]\n", "[sensors]\nrate_lowpass_hz = [100.0, 1e6]\n[faults]\n"),
        "rate_lowpass_hz = 1000000.0 Hz is invalid: allowed a cut-off at or below the Nyquist frequency 500 Hz"),
    # Was: "Scenario.duration = 1e9 s is invalid ..." without the file or the spec key.
    "a segment longer than a run records": (_edit("duration = 1.5", "duration = 1e9"),
                                            "the spec's segment is invalid (segment.duration"),
}


@pytest.mark.parametrize("name", list(BAD_SPECS))
def test_a_bad_spec_is_refused_in_one_line_naming_the_file_and_key(tmp_path, name, capsys):
    text, needle = BAD_SPECS[name]
    spec = write_spec(tmp_path, text)
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["dataset", "--spec", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"hoist-mj dataset: error: {spec}: "), err
    assert needle in err, err
    assert not (out / "samples").exists()


def test_a_sensor_noise_beyond_float32_fails_the_sample_instead_of_storing_inf(tmp_path):
    # Was: stored as inf in the float32 channel, with a RuntimeWarning ("overflow encountered in cast") only.
    spec = load_spec(write_spec(tmp_path, _edit("[faults]\n", "[sensors]\nacc_noise = 1e300\n[faults]\n")))
    with pytest.raises(ParameterError, match=r"record channel 'acc_top_m_s2' = .*e\+\d{3} m/s\^2 at tick \d+: "
                                             r"allowed finite values \(a float32 channel holds at most 3.4e\+38\)"):
        run_sample(spec, 0)
