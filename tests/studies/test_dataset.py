"""hoist-mj dataset: the spec, the draw from (seed, i), the record channels, the Parquet files, resume."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from dataset_testing import SMALL_SPEC, dataset_bytes, write_spec

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import default_config
from hoist_mj.model.faults import Bend, Step
from hoist_mj.model.guide import fault_times
from hoist_mj.model.params import Config
from hoist_mj.model.record import shoe_noise
from hoist_mj.model.sensors import SensorParams, Sensors
from hoist_mj.sim import loop
from hoist_mj.studies.dataset import RECORD_CHANNELS, build_dataset, draw_sample, load_spec, record_channels
from hoist_mj.studies.dataset.spec import SCHEMA, spec_from_dict
from hoist_mj.studies.sweep import ExecutorSpec

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "examples" / "dataset.toml"


@pytest.fixture(scope="module")
def default_spec():
    return load_spec(DEFAULT_SPEC)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The small spec built once, serially: the reference every other build is compared with."""
    folder = tmp_path_factory.mktemp("small")
    spec = load_spec(write_spec(folder))
    res = build_dataset(spec, folder / "out", ExecutorSpec(workers=1), show_progress=False)
    return spec, folder / "out", res


# --------------------------------------------------------------------------- the spec
def test_the_default_spec_loads_without_warnings_and_every_key_has_its_normal_form(default_spec):
    assert default_spec.warnings == ()
    assert default_spec.n == 2000 and default_spec.seed == 0
    assert set(default_spec.values) == {".".join(p) for p in SCHEMA}
    assert default_spec.values["motion.speed"] == [6.0, 12.0]
    assert default_spec.values["segment.controller"] == {"none": 1.0, "passive_on": 1.0, "fuzzy_skyhook": 1.0}
    assert default_spec.shift["motion.speed"] == [12.0, 15.0]


def test_the_fingerprint_changes_with_every_input(default_spec):
    fp = default_spec.fingerprint("code-a")
    assert default_spec.fingerprint("code-a") == fp
    assert default_spec.fingerprint("code-b") != fp
    assert default_spec.with_overrides(seed=1).fingerprint("code-a") != fp
    assert default_spec.with_overrides(n=10).fingerprint("code-a") != fp
    edited = dataclasses.replace(default_spec, values={**default_spec.values, "motion.speed": [6.0, 12.5]})
    assert edited.fingerprint("code-a") != fp


def test_the_file_order_of_a_choice_does_not_change_the_spec():
    a = spec_from_dict(_dict(SMALL_SPEC))
    b = spec_from_dict(_dict(SMALL_SPEC.replace("{ none = 1, passive_on = 1 }", "{ passive_on = 1, none = 1 }")))
    assert a == b and a.fingerprint("c") == b.fingerprint("c")


def _dict(text: str) -> dict:
    import tomllib

    return tomllib.loads(text)


# --------------------------------------------------------------------------- the draw
def test_sample_i_depends_on_seed_and_i_only(default_spec):
    big, small = default_spec.with_overrides(n=100_000), default_spec.with_overrides(n=10)
    for i in (0, 7):
        a, b = draw_sample(big, i), draw_sample(small, i)
        assert a.params == b.params and a.faults == b.faults and a.split == b.split
    assert draw_sample(default_spec, 7).params != draw_sample(default_spec, 8).params
    assert draw_sample(default_spec, 7).params != draw_sample(default_spec.with_overrides(seed=1), 7).params


@pytest.mark.slow
def test_split_shares_follow_the_spec(default_spec):
    n = 1000
    splits = [draw_sample(default_spec, i).split for i in range(n)]
    v = default_spec.values
    shares = {"shift": v["splits.shift"]}
    shares.update({s: (1 - v["splits.shift"]) * v[f"splits.{s}"] for s in ("train", "validation", "test")})
    for s, p in shares.items():
        # Binomial counts: within 4 standard deviations of n p.
        assert abs(splits.count(s) - n * p) <= 4 * math.sqrt(n * p * (1 - p)), (s, splits.count(s))


def test_draws_stay_in_their_ranges_and_every_roller_passes_every_fault_inside_the_segment(default_spec):
    v, sh = default_spec.values, default_spec.shift
    for i in range(150):
        d = draw_sample(default_spec, i)
        ranges = {**v, **sh} if d.split == "shift" else v
        for key in ("motion.speed", "hoist.m", "sensors.acc_noise", "hoist.k_r"):
            lo, hi = ranges[key]
            assert lo <= d.params[key.replace(".", "_")] <= hi, (i, key)
        assert v["faults.count"][0] <= len(d.faults) <= v["faults.count"][1]
        hoist, scenario = d.config.hoist, d.config.scenario
        times = fault_times(hoist, scenario)  # per fault: first roller in, last roller out (s)
        assert np.all(times[:, 0] > 0) and np.all(times[:, 1] <= scenario.duration - v["segment.tail"] + 1e-9), i
        spans = sorted(f.span() for f in d.faults)
        for (_, a1), (b0, _) in zip(spans, spans[1:]):
            assert b0 - a1 >= v["faults.spacing"] - 1e-9, (i, spans)


@pytest.mark.slow
def test_shift_samples_are_drawn_outside_the_in_range_ones(default_spec):
    draws = [draw_sample(default_spec, i) for i in range(300)]
    shifted = [d for d in draws if d.split == "shift"]
    normal = [d for d in draws if d.split != "shift"]
    assert shifted and normal
    assert min(d.params["motion_speed"] for d in shifted) >= max(d.params["motion_speed"] for d in normal)
    assert min(d.params["hoist_m"] for d in shifted) >= max(d.params["hoist_m"] for d in normal)


# --------------------------------------------------------------------------- the record channels
def test_the_record_noise_is_the_noise_the_sensor_chain_gave_the_controller():
    # Unit noise, no bias, true velocities: the Sensors' readings of zero signals are their standard normals.
    params = SensorParams(acc_noise=1.0, stroke_noise=1.0, seed=11)
    sensors = Sensors(params, 0.001)
    ticks = 2100  # more than two of the chain's blocks of draws
    zero = np.zeros(4)
    seen = np.array([[m.acc, *m.deflection] for m in (sensors.observe(0.0, zero, zero, zero, zero)
                                                      for _ in range(ticks))])
    noise = shoe_noise(params, ticks)  # what the record module adds to a run's channels
    np.testing.assert_array_equal(seen[:, 0], noise[:, 0])
    np.testing.assert_array_equal(seen[:, 1:], noise[:, 5:9])


@pytest.mark.parametrize("fault", [Bend(side="A", position=12.0, amplitude=0.008, length=2.0),
                                   Step(side="B", position=12.0, height=0.01)])
def test_the_shoe_level_acceleration_is_the_period_mean_the_prototypes_accelerometer_gives(fault):
    cfg = default_config()
    scenario = dataclasses.replace(cfg.scenario, duration=3.0, faults=(fault,))
    config = Config(cfg.hoist, (fault,), scenario)
    res = loop.run(config, "passive_on")
    rec = record_channels(res, config)
    assert tuple(rec) == RECORD_CHANNELS
    t = res["t"]
    for name, shoe in (("acc_top_m_s2", 2), ("acc_bottom_m_s2", 0)):
        # Independent of the record's velocity difference: MuJoCo's accelerometer at the centre of mass plus the
        # pitch term (the central difference of the shoe's velocity minus the centre's), averaged over each
        # period by the trapezoid rule.  Both sides are second order in the 1 ms period; measured 0.9-1.6 % RMS
        # apart on prototype runs (the 1 ms contact transients of a roller on a fault), hence 3 %.
        inst = res["acc"] + np.gradient(res["container_v_at_shoe"][:, shoe] - res["v_c"], t)
        mean = 0.5 * (inst[1:] + inst[:-1])
        err = np.sqrt(np.mean((rec[name][1:] - mean) ** 2))
        assert err <= 0.03 * np.sqrt(np.mean(rec[name][1:] ** 2)), (name, err)
        assert rec[name][0] == 0.0  # ideal sensors, no previous sample at the first tick
    np.testing.assert_array_equal(rec["current_3_A"], 1.0)  # passive_on commands 1 A throughout
    np.testing.assert_array_equal(rec["stroke_2_m"], res["deflection"][:, 1])  # ideal sensors: the truth
    np.testing.assert_allclose(rec["position_m"], scenario.start_height + scenario.speed * t, rtol=0,
                               atol=1e-12)


def test_a_run_without_dampers_has_no_current_channels():
    cfg = default_config()
    fault = Step(side="A", position=12.0, height=0.01)
    config = Config(cfg.hoist, (fault,), dataclasses.replace(cfg.scenario, duration=1.0, faults=(fault,)))
    rec = record_channels(loop.run(config, "none"), config)
    assert all(rec[f"current_{i}_A"] is None for i in range(1, 5))
    assert rec["acc_top_m_s2"] is not None and rec["stroke_1_m"] is not None


def test_a_step_on_guide_a_pushes_the_container_towards_b_first():
    # +x points from guide A to guide B; a step into the side-A rollers pushes their shoes, then the container, +x.
    cfg = default_config()
    fault = Step(side="A", position=12.0, height=0.01)
    scenario = dataclasses.replace(cfg.scenario, duration=2.0, faults=(fault,))
    config = Config(cfg.hoist, (fault,), scenario)
    rec = record_channels(loop.run(config, "none"), config)
    big = np.flatnonzero(np.abs(rec["acc_top_m_s2"]) > 0.2 * np.abs(rec["acc_top_m_s2"]).max())
    assert rec["acc_top_m_s2"][big[0]] > 0


# --------------------------------------------------------------------------- the files
def test_the_dataset_loads_in_pandas_with_its_labels(small):
    spec, out, res = small
    samples = pd.read_parquet(out / "samples")
    labels = pd.read_parquet(out / "labels.parquet")
    assert len(samples) == spec.n == res.manifest["counts"]["samples"]
    assert sorted(samples.sample_id) == list(range(spec.n))
    assert set(samples.split) <= {"train", "validation", "test", "shift"}
    ticks = int(round(spec.values["segment.duration"] / 0.001)) + 1
    damped = samples.segment_controller != "none"
    assert damped.any() and (~damped).any()  # both kinds of sample, so both branches below are checked
    for ch in RECORD_CHANNELS:
        if ch.startswith("current_"):  # a record without MR dampers has no current columns
            assert all(len(x) == ticks for x in samples[ch][damped]), ch
            assert samples[ch][~damped].isna().all(), ch
        else:
            assert all(len(x) == ticks for x in samples[ch]), ch
    assert samples["acc_top_m_s2"].iloc[0].dtype == np.float32 and samples["time_s"].iloc[0].dtype == np.float64
    assert len(labels) == samples.n_faults.sum() == res.manifest["counts"]["faults"]
    for _, row in samples.iterrows():
        mine = labels[labels.sample_id == row.sample_id].sort_values("fault_index")
        assert list(mine.kind) == [f["kind"] for f in row.faults]
        np.testing.assert_array_equal(mine.position.to_numpy(), [f["position"] for f in row.faults])
        truth = draw_sample(spec, int(row.sample_id))
        assert [f.position for f in truth.faults] == [f["position"] for f in row.faults]
        assert (row.split, row.motion_speed) == (truth.split, truth.params["motion_speed"])
    # The columns carry their units.
    field = pq.read_schema(next((out / "samples").glob("part-*.parquet"))).field("motion_speed")
    assert field.metadata[b"unit"] == b"m/s"


def test_the_card_and_manifest_say_what_the_folder_holds(small):
    spec, out, res = small
    m = res.manifest
    assert m["status"] == "complete" and m["n"] == spec.n and m["seed"] == spec.seed
    assert len(m["shards"]) == 2 and m["labels"]["file"] == "labels.parquet"
    card = (out / "README.md").read_text()
    assert card.startswith("---\nconfigs:") and m["fingerprint"] in card
    for s, count in m["counts"]["per_split"].items():
        assert f"| {s} | {count} |" in card
    assert 'load_dataset("parquet", data_dir=' in card


@pytest.mark.slow
def test_one_worker_and_four_give_the_same_bytes(small, tmp_path):
    spec, out, _ = small
    spec1 = spec.with_overrides()
    spec1 = dataclasses.replace(spec1, values={**spec1.values, "shard_size": 1})
    build_dataset(spec1, tmp_path / "serial", ExecutorSpec(workers=1), show_progress=False)
    build_dataset(spec1, tmp_path / "four", ExecutorSpec(workers=4), show_progress=False)
    assert dataset_bytes(tmp_path / "serial") == dataset_bytes(tmp_path / "four")
    # Another shard size changes the files, not the samples.
    assert pd.read_parquet(tmp_path / "four" / "samples").sort_values("sample_id").reset_index(drop=True).drop(
        columns=["faults"]).equals(pd.read_parquet(out / "samples").sort_values("sample_id").reset_index(
            drop=True).drop(columns=["faults"]))


def test_a_finished_folder_is_refused_then_resumed_without_rerunning_or_forced(small, tmp_path, capsys):
    spec, out, _ = small
    before = dataset_bytes(out)
    spec_file = write_spec(tmp_path)
    assert main(["dataset", "--spec", str(spec_file), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "finished" in err and "--resume" in err and "--force" in err
    assert dataset_bytes(out) == before
    res = build_dataset(spec, out, ExecutorSpec(workers=1), resume=True, show_progress=False)
    assert res.ran == [] and res.reused == [0, 1] and dataset_bytes(out) == before
    res = build_dataset(spec, out, ExecutorSpec(workers=1), force=True, show_progress=False)
    assert res.ran == [0, 1] and dataset_bytes(out) == before


def test_the_command_writes_the_folder_and_prints_what_it_did(small, tmp_path, capsys):
    spec, out, _ = small
    spec_file = write_spec(tmp_path)
    assert main(["dataset", "--spec", str(spec_file), "--out", str(tmp_path / "cli"), "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert f"Dataset of {spec.n} samples" in text and "samples/min" in text
    assert dataset_bytes(tmp_path / "cli") == dataset_bytes(out)


_KILLABLE = SMALL_SPEC.replace("n = 4", "n = 8").replace("shard_size = 2", "shard_size = 1")


@pytest.mark.slow
def test_a_killed_build_resumes_to_the_uninterrupted_dataset(tmp_path):
    spec_file = write_spec(tmp_path, _KILLABLE)
    cut = tmp_path / "cut"
    # Its own session, so that killing the group takes every process of it.
    proc = subprocess.Popen([sys.executable, "-m", "hoist_mj.cli", "dataset", "--spec", str(spec_file), "--out",
                             str(cut), "--workers", "1"], start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while len(list((cut / "samples").glob("part-*.parquet"))) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, "the build ended before it could be killed"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    kept = sorted(p.name for p in (cut / "samples").glob("part-*.parquet"))
    assert 2 <= len(kept) < 8, "the kill must land part-way"
    assert not (cut / "labels.parquet").exists()
    spec = load_spec(spec_file)
    res = build_dataset(spec, cut, ExecutorSpec(workers=1), resume=True, show_progress=False)
    assert len(res.reused) == len(kept) and len(res.ran) == 8 - len(kept)
    build_dataset(spec, tmp_path / "full", ExecutorSpec(workers=1), show_progress=False)
    assert dataset_bytes(cut) == dataset_bytes(tmp_path / "full")


def test_hugging_face_datasets_loads_the_samples_and_labels_as_documented(small, tmp_path, monkeypatch):
    datasets = pytest.importorskip("datasets")  # not a dependency: checked where it is installed
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    spec, out, _ = small
    samples = datasets.load_dataset("parquet", data_dir=str(out / "samples"), split="train",
                                    cache_dir=str(tmp_path / "cache"))
    assert samples.num_rows == spec.n and sorted(samples["sample_id"]) == list(range(spec.n))
    labels = datasets.load_dataset("parquet", data_files=str(out / "labels.parquet"), split="train",
                                   cache_dir=str(tmp_path / "cache"))
    assert labels.num_rows == int(pd.read_parquet(out / "labels.parquet").shape[0])
    # The card's front matter names both configurations: the folder alone loads too.
    by_card = datasets.load_dataset(str(out), "labels", split="train", cache_dir=str(tmp_path / "cache"))
    assert by_card.num_rows == labels.num_rows
    assert datasets.load_dataset(str(out), split="train", cache_dir=str(tmp_path / "cache")).num_rows == spec.n


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_same_bytes(small, tmp_path):
    pytest.importorskip("distributed")
    spec, out, _ = small
    build_dataset(spec, tmp_path / "dask", ExecutorSpec(dask_local=2), show_progress=False)
    assert dataset_bytes(tmp_path / "dask") == dataset_bytes(out)
