"""Survey: --bin bounded before any run, band totals that add up to the travel, the output folder checked before
the runs, survey.csv / survey.json written atomically, strict JSON."""

from __future__ import annotations

import json
import math

import pytest
from hostile_inputs import SHORT, one_line_error

from hoist_mj import io_safe
from hoist_mj.cli.main import main
from hoist_mj.errors import OutputError
from hoist_mj.model.config_io import load_config
from hoist_mj.sim import loop
from hoist_mj.studies.survey import run_survey


@pytest.fixture
def no_runs(monkeypatch):
    """Any run is a failure of the test: refusals must come first."""
    def forbidden(*a, **k):
        raise AssertionError("a run started before the input was checked")
    monkeypatch.setattr(loop, "run", forbidden)


@pytest.mark.parametrize("bin_", ["0", "-1", "nan", "inf", "1e9", "0.0001"])
def test_a_bin_the_survey_cannot_use_is_refused_before_any_run(tmp_path, toml, capsys, no_runs, bin_):
    assert main(["survey", "--config", str(toml(SHORT)), "--controllers", "none", "--bin", bin_,
                 "--out", str(tmp_path / "o")]) == 2
    line = one_line_error(capsys)
    # The 2.5 s run travels 22.5 m at 9 m/s, 9 mm per 1 ms sample.
    assert f"--bin {float(bin_)!r} m is invalid" in line and "0.009 m" in line and "22.5 m" in line, line


def test_a_file_as_the_output_folder_is_refused_before_any_run(tmp_path, toml, capsys, no_runs):
    (tmp_path / "o").write_text("not a folder")
    assert main(["survey", "--config", str(toml(SHORT)), "--controllers", "none", "--out", str(tmp_path / "o")]) == 2
    assert "is a file" in one_line_error(capsys)


@pytest.mark.parametrize("bin_", [0.01, 1.0, 7.0])
def test_the_metres_in_the_bands_add_up_to_the_travel(tmp_path, toml, bin_):
    doc = run_survey(load_config(toml(SHORT)), tmp_path, ["none"], plant_kind="analytic", bin_length=bin_).doc
    assert sum(doc["controllers"]["none"]["metres_per_band"].values()) == pytest.approx(22.5, rel=1e-12)
    assert doc["travel_m"] == [0.0, 22.5]


def test_survey_json_is_strict_and_a_full_disk_keeps_the_earlier_files(tmp_path, toml, monkeypatch):
    cfg = load_config(toml(SHORT))
    run_survey(cfg, tmp_path, ["none"], plant_kind="analytic")
    doc = json.loads((tmp_path / "survey.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert doc["bands_m_s2"]["critical"][1] is None and math.isclose(doc["bands_m_s2"]["poor"][1], 0.5 * 9.80665)
    before = {n: (tmp_path / n).read_bytes() for n in ("survey.csv", "survey.json")}

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io_safe.os, "fsync", disk_full)
    with pytest.raises(OutputError, match=r"survey\.csv: cannot write: No space left on device"):
        run_survey(cfg, tmp_path, ["none", "passive_on"], plant_kind="analytic")
    assert {n: (tmp_path / n).read_bytes() for n in before} == before  # the earlier good files, whole
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".survey")]  # and no temporary left


@pytest.mark.parametrize("names, match", [([], "non-empty list"), ("none", "non-empty list"),
                                          (["none", "none"], "named more than once"), (["nope"], "unknown")])
def test_the_python_api_refuses_a_bad_controller_list_before_any_run(tmp_path, toml, no_runs, names, match):
    from hoist_mj.errors import ParameterError

    with pytest.raises(ParameterError, match=match):
        run_survey(load_config(toml(SHORT)), tmp_path / "o", names, plant_kind="analytic")
