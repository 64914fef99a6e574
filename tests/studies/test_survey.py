"""Shaft survey: per-metre peaks, bands, files, the command."""

import csv

import numpy as np
import pytest

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.studies.survey import G, band_of, per_metre, run_survey


def test_per_metre_peak_is_the_largest_sample_in_each_bin():
    z = np.array([0.1, 0.5, 0.9, 1.2, 1.7, 3.5])
    v = np.array([1.0, 3.0, 2.0, 5.0, 4.0, 7.0])
    out = per_metre(z, v, np.arange(0.0, 5.0, 1.0))
    np.testing.assert_array_equal(out[:2], [3.0, 5.0])
    assert np.isnan(out[2]) and out[3] == 7.0


def test_bands_follow_the_practitioners_limits():
    assert band_of(0.2 * G) == "acceptable" and band_of(0.3 * G) == "poor" and band_of(0.6 * G) == "critical"


@pytest.fixture
def short_shaft():
    return config_from_dict({"scenario": {"profile": "trapezoid", "speed": 6.0, "acceleration": 1.5,
                                          "deceleration": 1.5, "travel": 40.0, "duration": 12.0},
                             "faults": [{"kind": "step", "height": 0.01}, {"kind": "bump", "side": "B",
                                                                           "position": 20.0, "height": 0.005}]})


def test_survey_writes_csv_figure_and_summary(tmp_path, short_shaft):
    from hoist_mj.views.survey_figure import plot

    survey = run_survey(short_shaft, tmp_path, ["none", "passive_on"], plant_kind="analytic")
    doc = survey.doc
    plot(survey.table, survey.controllers, short_shaft, tmp_path / "survey.png")
    rows = list(csv.DictReader((tmp_path / "survey.csv").read_text().splitlines()))
    assert len(rows) == 40 and set(rows[0]) == {"position_m", "none_peak_acc_m_s2", "none_peak_roller_force_n",
                                               "passive_on_peak_acc_m_s2", "passive_on_peak_roller_force_n"}
    none = doc["controllers"]["none"]
    assert sum(none["metres_per_band"].values()) == 40.0
    assert (tmp_path / "survey.png").stat().st_size > 0
    # The worst metre is where the step is met (upper shoes at 8.5 m: the centre near 4.35 m).
    assert 3.0 < none["worst_position_m"] < 12.0


def test_survey_command(tmp_path, short_shaft, capsys):
    from hoist_mj.model.config_io import save_config
    save_config(short_shaft, tmp_path / "c.toml")
    assert main(["survey", "--config", str(tmp_path / "c.toml"), "--plant", "analytic", "--controllers", "none",
                 "--out", str(tmp_path / "o")]) == 0
    assert "acceptable m" in capsys.readouterr().out
