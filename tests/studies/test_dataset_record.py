"""A dataset sample is the record ``hoist-mj simulate --record`` writes for the same config (issue 18's promise:
a synthetic trip and a measured one look alike), through the one record module."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from dataset_testing import build_serial

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import config_to_toml
from hoist_mj.model.record import CURRENTS, STROKES, read_record
from hoist_mj.studies.dataset import RECORD_CHANNELS, draw_sample

#: Two 2 s segments on the prototype with the realistic chain: one without dampers, one semi-active.
SPEC = """\
n = 2
seed = 5
shard_size = 2
[segment]
duration = 2.0
start_height = [30.0, 60.0]
tail = 0.2
controller = { none = 1, fuzzy_skyhook = 1 }
[motion]
speed = [8.0, 10.0]
[faults]
count = [1, 2]
spacing = 1.0
[faults.step]
weight = 1
height = [0.004, 0.01]
away = 0.3
[faults.gap]
weight = 1
width = [0.01, 0.03]
[splits]
train = 1.0
validation = 0.0
test = 0.0
shift = 0.0
"""


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dsrec")
    spec, _ = build_serial(folder, SPEC)
    return spec, folder, pd.read_parquet(folder / "out" / "samples")


def test_the_spec_draws_one_sample_without_dampers_and_one_with(built):
    spec, _, samples = built
    assert sorted(samples.segment_controller) == ["fuzzy_skyhook", "none"]


@pytest.mark.parametrize("controller", ["none", "fuzzy_skyhook"])
def test_a_dataset_sample_is_the_record_simulate_writes_for_its_config(built, controller, tmp_path):
    spec, _, samples = built
    row = samples[samples.segment_controller == controller].iloc[0]
    draw = draw_sample(spec, int(row.sample_id))
    assert draw.controller == controller
    config = tmp_path / "sample.toml"
    config.write_text(config_to_toml(draw.config), encoding="utf-8")
    record = tmp_path / "trip.csv"
    rc = main(["simulate", "--config", str(config), "--controller", controller, "--plant", "prototype",
               "--record", str(record), "--out", str(tmp_path / "sim"), "--json"])
    assert rc in (0, 1)  # 1: the run warned (a contact loss on a gap), the record is written all the same
    cols = read_record(record).columns()
    # The CSV's printed precision against the dataset's float32 (docs/record.md): accelerations 6 significant
    # digits (relative 5e-6, float32 adds 6e-8), strokes 0.1 um (absolute 5e-8 m), currents 5 digits (relative 5e-5),
    # time and position 9 digits.  A different noise draw, sensor chain or acceleration definition misses by orders more
    # (the noise alone is 0.015-0.03 m/s^2 RMS).
    tol = {"time_s": (1e-8, 1e-12), "position_m": (1e-8, 1e-9), "acc_top_m_s2": (6e-6, 1e-9),
           "acc_bottom_m_s2": (6e-6, 1e-9), **{c: (0.0, 6e-8) for c in STROKES},
           **{c: (5.1e-5, 1e-9) for c in CURRENTS}}
    for ch in RECORD_CHANNELS:
        value = row[ch]
        if ch in CURRENTS and controller == "none":
            assert value is None and ch not in cols, ch  # no damper: no current columns, as simulate writes
            continue
        rtol, atol = tol[ch]
        np.testing.assert_allclose(np.asarray(value, dtype=float), cols[ch], rtol=rtol, atol=atol, err_msg=ch)
    assert set(cols) == {ch for ch in RECORD_CHANNELS if row[ch] is not None}
