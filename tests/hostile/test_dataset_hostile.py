"""hoist-mj dataset under attack: bad specs, broken shards, an edited spec, Ctrl-C, a full disk, odd paths."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dataset_testing import SMALL_SPEC, dataset_bytes, write_spec
from dataset_testing import edit_spec as _edit

from hoist_mj.cli.main import main
from hoist_mj.errors import OutputError
from hoist_mj.studies.dataset import build_dataset, load_spec
from hoist_mj.studies.dataset import engine as dataset_engine
from hoist_mj.studies.sweep import ExecutorSpec


def _run(*argv) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, "-m", "hoist_mj.cli", *argv], capture_output=True, text=True, timeout=300)
    return proc.returncode, proc.stderr


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The small dataset built once, untouched: what every repaired build must equal byte for byte."""
    folder = tmp_path_factory.mktemp("clean")
    spec = load_spec(write_spec(folder))
    build_dataset(spec, folder / "out", ExecutorSpec(workers=1), show_progress=False)
    return spec, dataset_bytes(folder / "out")


# --------------------------------------------------------------------------- bad specs: one line naming the key


BAD_SPECS = {
    "unknown top-level key": (SMALL_SPEC + "sampels = 3\n", "unknown key 'sampels'"),
    "misspelt key": (_edit("speed = [9.0, 11.0]", "sped = [9.0, 11.0]"), "did you mean 'speed'"),
    "misspelt section": (_edit("[motion]", "[motoin]"), "did you mean 'motion'"),
    "unknown fault kind": (_edit("[faults.gap]", "[faults.gapp]"), "unknown fault kind 'gapp'"),
    "distributed fault kind": (_edit("[faults.gap]", "[faults.random]"), "not labelled faults"),
    "unknown controller": (_edit("passive_on = 1 }", "pasive_on = 1 }"), "did you mean 'passive_on'"),
    "negative range": (_edit("speed = [9.0, 11.0]", "speed = [-9.0, 11.0]"), "motion.speed = [-9.0, 11.0] m/s"),
    "NaN": (_edit("speed = [9.0, 11.0]", "speed = [nan, 11.0]"), "motion.speed = [nan, 11.0]"),
    "infinite": (_edit("width = [0.01, 0.03]", "width = [0.01, inf]"), "faults.gap.width = [0.01, inf]"),
    "low above high": (_edit("speed = [9.0, 11.0]", "speed = [11.0, 9.0]"), "low > high"),
    "not a range": (_edit("speed = [9.0, 11.0]", 'speed = "fast"'), "motion.speed = 'fast'"),
    "three numbers": (_edit("speed = [9.0, 11.0]", "speed = [9.0, 10.0, 11.0]"), "allowed [low, high]"),
    "weights summing to zero": (_edit("{ none = 1, passive_on = 1 }", "{ none = 0, passive_on = 0 }"),
                                "weights sum to zero"),
    "negative weight": (_edit("{ none = 1, passive_on = 1 }", "{ none = -1, passive_on = 1 }"),
                        "segment.controller.none = -1"),
    "kind weights summing to zero": (_edit("weight = 1\nheight", "weight = 0\nheight").replace(
        "weight = 1\nwidth", "weight = 0\nwidth"), "fault kind weights sum to zero"),
    "a fault that cannot fit": (_edit("count = [1, 2]", "count = [1, 40]"), "cannot fit in the segment"),
    "a gap that swallows the roller": (_edit("width = [0.01, 0.03]", "width = [0.01, 0.4]"),
                                       "swallows the roller"),
    "a step taller than the roller": (_edit("height = [0.004, 0.01]", "height = [0.004, 0.2]"),
                                      "cannot be rolled over"),
    "faces on the end stops": (_edit("height = [0.004, 0.01]", "height = [0.004, 0.049]"), "end stop"),
    "n = 0": (_edit("n = 4", "n = 0"), "n = 0 is invalid"),
    "no n and no --n": (_edit("n = 4\n", ""), "n is missing"),
    "huge n": (_edit("n = 4", "n = 1_000_000_000"), "allowed an integer from 1 to 10,000,000"),
    "fractional n": (_edit("n = 4", "n = 2.5"), "not an integer"),
    "shard size 0": (_edit("shard_size = 2", "shard_size = 0"), "shard_size = 0"),
    "splits not summing to 1": (_edit("test = 0.25", "test = 0.5"), "summing to 1"),
    "shift overlapping its range": (_edit('"motion.speed" = [11.0, 12.0]', '"motion.speed" = [10.0, 12.0]'),
                                    "overlaps motion.speed"),
    "shift without its share": (_edit("shift = 0.25", "shift = 0.0"), "never drawn"),
    "shifting the duration": (SMALL_SPEC + '"segment.duration" = 3.0\n', "cannot be shifted"),
    "sensor seed": (_edit("[faults]", "[sensors]\nseed = 3\n[faults]"), "drawn per sample"),
    "missing speed": (_edit("speed = [9.0, 11.0]", ""), "motion.speed is missing"),
    "a tail as long as the segment": (_edit("tail = 0.2", "tail = 1.5"), "segment.tail = 1.5 s"),
    "a bad plant": (_edit("[faults]", "[hoist]\nm = [-1.0, 100.0]\n[faults]"), "hoist.m = [-1.0, 100.0] kg"),
    "a section that is not a table": (_edit("[segment]", "segment = 3\n[segment2]"), "[segment] must be a table"),
}


@pytest.mark.parametrize("name", list(BAD_SPECS))
def test_a_bad_spec_is_refused_in_one_line_naming_the_key(tmp_path, name, capsys):
    text, needle = BAD_SPECS[name]
    spec = write_spec(tmp_path, text)
    out = tmp_path / "out"
    assert main(["dataset", "--spec", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hoist-mj dataset: error: "), err
    assert needle in err, err
    assert not (out / "samples").exists()


def test_a_spec_that_is_not_toml_or_missing_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("n = = 3\n")
    for path in (bad, tmp_path / "missing.toml", tmp_path):
        assert main(["dataset", "--spec", str(path), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(path) in err, err


@pytest.mark.parametrize("argv, needle", [(["--n", "0"], "--n = 0 is invalid"), (["--n", "-5"], "--n = -5"),
                                          (["--seed", "-1"], "--seed = -1"),
                                          (["--n", "100000000"], "allowed an integer from 1 to 10,000,000"),
                                          (["--workers", "0"], "workers = 0"),
                                          (["--config", "x.toml"], "--config x.toml: not used by dataset")])
def test_bad_command_line_values_are_one_line(tmp_path, argv, needle, capsys):
    spec = write_spec(tmp_path)
    assert main(["dataset", "--spec", str(spec), "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


def test_a_bump_shorter_than_the_prototype_resolves_is_warned_about(tmp_path):
    text = SMALL_SPEC.replace("[faults.gap]", "[faults.bump]\nweight = 1\nheight = [0.003, 0.01]\n"
                              "length = [0.05, 0.3]\n[faults.gap]")
    spec = load_spec(write_spec(tmp_path, text))
    assert len(spec.warnings) == 1 and "faults.bump.length down to 0.05 m" in spec.warnings[0]


@pytest.mark.slow
def test_a_dataset_too_big_for_the_disk_is_refused_before_anything_runs(tmp_path, monkeypatch):
    spec = load_spec(write_spec(tmp_path)).with_overrides(n=10_000_000)

    class Tiny:
        free = 10**9  # 1 GB free

    monkeypatch.setattr(dataset_engine.shutil, "disk_usage", lambda path: Tiny)
    with pytest.raises(OutputError, match=r"needs at least .* GB .* has 1 GB free"):
        build_dataset(spec, tmp_path / "out", ExecutorSpec(workers=1), show_progress=False)
    assert not list((tmp_path / "out").glob("samples/part-*"))


def test_an_output_path_that_is_a_file_is_refused(tmp_path, capsys):
    spec = write_spec(tmp_path)
    f = tmp_path / "file"
    f.write_text("mine")
    assert main(["dataset", "--spec", str(spec), "--out", str(f)]) == 2
    assert "is a file" in capsys.readouterr().err and f.read_text() == "mine"


# --------------------------------------------------------------------------- broken folders
def _build_in(tmp_path: Path, clean_spec) -> Path:
    out = tmp_path / "out"
    build_dataset(clean_spec, out, ExecutorSpec(workers=1), show_progress=False)
    return out


@pytest.mark.parametrize("damage", ["flip a byte", "truncate", "empty", "garbage"])
def test_a_corrupted_shard_is_found_on_resume_and_made_again(tmp_path, clean, damage):
    spec, reference = clean
    out = _build_in(tmp_path, spec)
    shard = sorted((out / "samples").glob("part-*.parquet"))[1]
    data = bytearray(shard.read_bytes())
    if damage == "flip a byte":
        data[len(data) // 3] ^= 0xFF  # inside a data page: only the page checksum can tell
    elif damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "empty":
        data = bytearray()
    else:
        data = bytearray(b"PAR1" + os.urandom(1000) + b"PAR1")
    shard.write_bytes(bytes(data))
    said = []
    res = build_dataset(spec, out, ExecutorSpec(workers=1), resume=True, show_progress=False, notify=said.append)
    assert res.ran == [1] and res.reused == [0] and res.repaired == [shard.name]
    assert len(said) == 1 and shard.name in said[0] and "made again" in said[0]
    assert dataset_bytes(out) == reference


def test_a_spec_edited_between_runs_is_refused_on_resume(tmp_path, clean, capsys):
    spec, reference = clean
    out = _build_in(tmp_path, spec)
    edited = write_spec(tmp_path, SMALL_SPEC.replace("speed = [9.0, 11.0]", "speed = [9.0, 10.5]"), "edited.toml")
    assert main(["dataset", "--spec", str(edited), "--out", str(out), "--resume", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "different dataset" in err and "fingerprint" in err, err
    assert dataset_bytes(out) == reference  # nothing touched
    # Another seed is another dataset too; --force builds the new one.
    same = write_spec(tmp_path)
    assert main(["dataset", "--spec", str(same), "--out", str(out), "--resume", "--seed", "4", "--workers", "1"]) == 2
    assert "different dataset" in capsys.readouterr().err
    assert main(["dataset", "--spec", str(edited), "--out", str(out), "--force", "--workers", "1"]) == 0
    assert dataset_bytes(out) != reference


def test_a_shard_of_another_dataset_is_refused_on_resume(tmp_path, clean):
    spec, _ = clean
    out = _build_in(tmp_path, spec)
    other = load_spec(write_spec(tmp_path, SMALL_SPEC.replace("seed = 3", "seed = 5"), "other.toml"))
    build_dataset(other, tmp_path / "other", ExecutorSpec(workers=1), show_progress=False)
    (out / "dataset.json").unlink()  # nothing but the shard itself can tell
    (out / "samples" / "part-00001.parquet").write_bytes((tmp_path / "other" / "samples" /
                                                           "part-00001.parquet").read_bytes())
    with pytest.raises(OutputError, match="made by another dataset"):
        build_dataset(spec, out, ExecutorSpec(workers=1), resume=True, show_progress=False)


def test_a_users_own_readme_is_not_taken_for_a_dataset(tmp_path, clean):
    spec, reference = clean
    out = tmp_path / "out"
    out.mkdir()
    (out / "README.md").write_text("my notes")
    build_dataset(spec, out, ExecutorSpec(workers=1), show_progress=False)  # not refused: nothing of a dataset there
    assert dataset_bytes(out) == reference


def test_a_full_disk_leaves_no_partial_shard_and_the_build_resumes(tmp_path, clean, monkeypatch, capsys):
    spec, reference = clean
    spec_file = write_spec(tmp_path)
    out = tmp_path / "out"
    from hoist_mj import io_safe

    real = io_safe._fsync

    def full_from_the_second_shard(tmp):
        # Shards are written through io_safe (temporary name, fsync, rename): the second one finds the disk full.
        if ".part-00001" in Path(tmp).name or "part-00001" in Path(tmp).name:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(tmp)

    monkeypatch.setattr(io_safe, "_fsync", full_from_the_second_shard)
    assert main(["dataset", "--spec", str(spec_file), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and "part-00001.parquet" in err, err
    assert sorted(p.name for p in (out / "samples").iterdir()) == ["part-00000.parquet"]  # no temporary either
    assert json.loads((out / "dataset.json").read_text())["status"] == "interrupted"
    monkeypatch.setattr(io_safe, "_fsync", real)
    assert main(["dataset", "--spec", str(spec_file), "--out", str(out), "--workers", "1", "--resume"]) == 0
    assert dataset_bytes(out) == reference


def _as_from_a_terminal():
    # A command started from a shell: Ctrl-C at its default disposition, unblocked (see tests/studies/test_sweep.py).
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@pytest.mark.slow
@pytest.mark.parametrize("executor_args", [["--workers", "1"], ["--workers", "2"]])
def test_ctrl_c_prints_one_line_keeps_the_shards_and_resume_finishes(tmp_path, clean, executor_args):
    spec, _ = clean
    text = SMALL_SPEC.replace("shard_size = 2", "shard_size = 1")
    spec_file = write_spec(tmp_path, text)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "hoist_mj.cli", "dataset", "--spec", str(spec_file), "--out",
                             str(out), *executor_args], start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_as_from_a_terminal)
    try:
        deadline = time.monotonic() + 300
        while not list(out.glob("samples/part-*.parquet")):
            assert proc.poll() is None and time.monotonic() < deadline, "the build ended before Ctrl-C"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C goes to the whole group
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    if proc.returncode == 0:
        pytest.skip("the build finished before Ctrl-C landed")
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("hoist-mj dataset: interrupted; ") and "--resume" in err
    assert json.loads((out / "dataset.json").read_text())["status"] == "interrupted"
    assert not [p for p in (out / "samples").iterdir() if not p.name.startswith("part-")]  # no temporaries
    code, err = _run("dataset", "--spec", str(spec_file), "--out", str(out), "--workers", "1", "--resume")
    assert code == 0, err
    assert [json.loads((out / "dataset.json").read_text())["counts"]["samples"]] == [spec.n]
    build_dataset(load_spec(spec_file), tmp_path / "full", ExecutorSpec(workers=1), show_progress=False)
    assert dataset_bytes(out) == dataset_bytes(tmp_path / "full")


@pytest.mark.slow
def test_relative_paths_from_another_folder(tmp_path, clean):
    spec, reference = clean
    (tmp_path / "specs").mkdir()
    write_spec(tmp_path / "specs")
    (tmp_path / "elsewhere").mkdir()
    proc = subprocess.run([sys.executable, "-m", "hoist_mj.cli", "dataset", "--spec", "../specs/spec.toml", "--out",
                           "../data", "--workers", "1"], cwd=tmp_path / "elsewhere", capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert dataset_bytes(tmp_path / "data") == reference



@pytest.mark.parametrize("position", [64.5824386139844, 8.5, 412.37])
def test_a_curved_fault_far_up_the_shaft_has_an_envelope_up_to_the_grids_edge(position):
    # Found by the dataset generator (start heights up to 400 m): the roller envelope's grid step carries
    # rounding far up the shaft, and the query nearest the grid's end indexed one sample past it.
    import numpy as np

    from hoist_mj.model.faults import Bump, guide_profile

    bump = Bump(side="A", height=0.0116, length=0.47, position=position)
    prof = guide_profile("A", ((0, bump),), 0.15)
    lo, hi = bump.span()
    z = np.linspace(lo - 0.6, hi + 0.6, 200_001)  # every 7 um: queries land at the grid's inner edges
    y, slope = prof.envelope(z)
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(slope))
    assert y.max() == pytest.approx(bump.height, rel=1e-3) and y[0] == 0.0 and y[-1] == 0.0


def test_ctrl_c_disguised_as_another_error_by_the_call_it_lands_in_still_stops_the_build(tmp_path, monkeypatch):
    # pybind11 turns a KeyboardInterrupt raised while it converts MuJoCo's arguments into a TypeError (seen
    # here): the serial build must stop on it, not record the sample as failed and go on.
    from hoist_mj.studies.dataset import shards

    def run_sample(spec, i):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the handler runs here
        except KeyboardInterrupt:
            raise TypeError("incompatible function arguments") from None
        raise AssertionError("Ctrl-C never arrived")

    monkeypatch.setattr(shards, "run_sample", run_sample)
    spec = load_spec(write_spec(tmp_path))
    # Ctrl-C at its default, as a command started from a terminal has it (a background job ignores it).
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            build_dataset(spec, tmp_path / "out", ExecutorSpec(workers=1), show_progress=False)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the build put it back
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert json.loads((tmp_path / "out" / "dataset.json").read_text())["status"] == "interrupted"
    assert not list((tmp_path / "out" / "samples").glob("part-*"))
