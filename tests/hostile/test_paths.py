"""One path rule: a file named in a TOML (config, benchmark scenarios, sweep grid) is read from that TOML's
folder, never from the current one; an error about such a file names the TOML that points to it."""

from __future__ import annotations

import pytest

from hoist_mj.errors import UserError
from hoist_mj.model.config_io import config_from_dict, load_config
from hoist_mj.studies import sweep
from hoist_mj.studies.benchmark import load_scenarios

GOOD = "position_m,offset_m\n8.0,0.0\n8.5,0.01\n9.5,0.0\n"
DECOY = "position_m,offset_m\n8.0,0.0\n8.5,0.004\n9.5,0.0\n"


@pytest.fixture
def two_folders(tmp_path, monkeypatch):
    """``here`` holds the TOML files and their survey.csv; the current folder ``elsewhere`` holds a decoy."""
    here, elsewhere = tmp_path / "here", tmp_path / "elsewhere"
    here.mkdir()
    elsewhere.mkdir()
    (here / "survey.csv").write_text(GOOD)
    (elsewhere / "survey.csv").write_text(DECOY)
    monkeypatch.chdir(elsewhere)
    return here


def _offset(cfg) -> float:
    return max(cfg.faults[0].offsets)


def test_benchmark_scenarios_read_a_relative_file_from_their_own_folder(two_folders):
    f = two_folders / "scen.toml"
    f.write_text('[train.a]\nfaults = [ { kind = "profile", file = "survey.csv" } ]\nscenario = { duration = 2.5 }\n'
                 '[heldout.b]\nscenario = { duration = 2.5 }\n')
    scen = load_scenarios(f)
    assert _offset(config_from_dict(scen.train["a"])) == 0.01  # not the decoy's 0.004 in the current folder


def test_sweep_grids_read_a_relative_file_from_their_own_folder(two_folders):
    g = two_folders / "grid.toml"
    g.write_text('controllers = ["none"]\n[grid]\n"faults.0.file" = ["survey.csv"]\n')
    grid, _, _ = sweep.load_grid(g)
    assert grid["faults.0.file"] == [str((two_folders / "survey.csv").resolve())]
    (two_folders / "c.toml").write_text('[[faults]]\nkind = "profile"\nfile = "survey.csv"\n')
    (case,) = sweep.make_cases(load_config(two_folders / "c.toml"), grid, ["none"], plant_kind="analytic")
    assert [p for p, _ in case.files] == [str((two_folders / "survey.csv").resolve())]


@pytest.mark.parametrize("where", ["config", "scenarios", "grid"])
def test_an_error_about_a_profile_file_names_the_toml_that_points_to_it(two_folders, where):
    (two_folders / "survey.csv").unlink()
    (two_folders / "elsewhere_only").mkdir()
    if where == "config":
        f = two_folders / "c.toml"
        f.write_text('[[faults]]\nkind = "profile"\nfile = "survey.csv"\n')
        call = lambda: load_config(f)  # noqa: E731
    elif where == "scenarios":
        f = two_folders / "scen.toml"
        f.write_text('[train.a]\nfaults = [ { kind = "profile", file = "survey.csv" } ]\n[heldout.b]\n')
        call = lambda: load_scenarios(f)  # noqa: E731
    else:
        f = two_folders / "grid.toml"
        f.write_text('controllers = ["none"]\n[grid]\n"faults.0.file" = ["survey.csv"]\n')
        call = lambda: sweep.load_grid(f)  # noqa: E731
    with pytest.raises(UserError) as err:
        call()
    text = str(err.value)
    assert str(f) in text and "survey.csv" in text and "\n" not in text, text
    # A folder where a file is expected is called a folder, not "not found".
    if where == "config":
        f.write_text('[[faults]]\nkind = "profile"\nfile = "elsewhere_only"\n')
        with pytest.raises(UserError, match=r"c\.toml: faults\[0\]: profile file .*elsewhere_only: is a folder"):
            load_config(f)
