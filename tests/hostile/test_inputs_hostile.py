"""Valid input accepted (a profile CSV with a byte-order mark), and the messages: a cycle that stops before the
fault, a fault index with no fault, a run that ends before validate's window, the Python API's wrong types."""

from __future__ import annotations

import pytest
from hostile_inputs import NO_FAULT, one_line_error

from hoist_mj.cli.main import main
from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import default_config, load_config, with_overrides
from hoist_mj.sim import loop
from hoist_mj.studies import sweep, validate

STOPS_SHORT = ('[scenario]\nprofile = "trapezoid"\nspeed = 6.0\nacceleration = 1.5\ndeceleration = 1.5\n'
               'travel = 5.0\nduration = 8.0\n')


def test_a_profile_csv_with_a_byte_order_mark_loads(tmp_path, toml):
    (tmp_path / "s.csv").write_bytes(b"\xef\xbb\xbfposition_m,offset_m\r\n8.0,0\r\n9.0,0.01\r\n10,0\r\n")
    cfg = load_config(toml('[[faults]]\nkind = "profile"\nfile = "s.csv"\n'))
    assert cfg.faults[0].positions == (8.0, 9.0, 10.0) and cfg.faults[0].offsets == (0.0, 0.01, 0.0)


@pytest.mark.parametrize("command", ["compare", "simulate", "validate"])
def test_a_cycle_that_stops_before_the_fault_says_so(tmp_path, toml, capsys, command):
    assert main([command, "--config", str(toml(STOPS_SHORT)), "--out", str(tmp_path / "o")]) == 2
    line = one_line_error(capsys)
    assert "inf" not in line and "scenario.travel = 5.0 m is invalid: the hoisting cycle stops" in line, line
    assert "before the last roller has passed the faults" in line


def test_a_fault_index_without_faults_says_there_is_none(toml):
    cfg = load_config(toml(NO_FAULT))
    with pytest.raises(ParameterError, match=r"the config has no fault \(allowed: add one") as err:
        with_overrides(cfg, {"faults.0.height": 0.01})
    assert "0--1" not in str(err.value)
    # A sweep grid naming that fault is refused once, before any case (not a failed row per case).
    with pytest.raises(ParameterError, match=r"grid key 'faults.0.height' is invalid: the config has no fault"):
        sweep.make_cases(cfg, {"faults.0.height": [0.01]}, ["none"], plant_kind="analytic")


def test_validate_with_a_run_that_ends_before_the_window_is_refused_before_the_runs(toml, monkeypatch):
    monkeypatch.setattr(validate.analytic_model, "simulate", lambda c: pytest.fail("ran"))
    cfg = load_config(toml("[scenario]\nduration = 1.0\n"))
    with pytest.raises(ParameterError, match=r"scenario.duration = 1.0 s is invalid: the post-passage window "
                                             r"starts at t = 1.3767 s"):
        validate.compare(cfg)


@pytest.mark.parametrize("argument, value", [("config", None), ("config", 3), ("controller", None),
                                             ("controller", {"kind": "pid"}), ("controller", 3)])
def test_cosim_run_says_what_it_expects(argument, value):
    args = {"config": default_config(), "controller": "none", **{argument: value}}
    with pytest.raises(ParameterError, match=rf"^{argument} = .* \({type(value).__name__}\) is invalid: allowed") as e:
        loop.run(args["config"], args["controller"], plant_kind="analytic")
    assert "\n" not in str(e.value)


def test_cosim_run_takes_a_dict_in_the_toml_layout_as_the_config():
    # Documented in loop.run: a dict is the defaults with those sections applied (config_io.config_from_dict).
    via_dict = loop.run({"hoist": {"m": 12000.0}, "scenario": {"duration": 2.5}}, "none", plant_kind="analytic")
    cfg = with_overrides(default_config(), {"hoist.m": 12000.0, "scenario.duration": 2.5})
    assert (via_dict["acc"] == loop.run(cfg, "none", plant_kind="analytic")["acc"]).all()


def test_a_grid_value_that_is_no_number_or_a_repeated_controller_is_refused_before_any_case(tmp_path):
    base = default_config()
    with pytest.raises(ParameterError, match=r"grid key 'scenario.speed' = \[9.0, nan\] is invalid: nan is not"):
        sweep.make_cases(base, {"scenario.speed": [9.0, float("nan")]}, ["none"], plant_kind="analytic")
    with pytest.raises(ParameterError, match=r"controller\(s\) 'none' named more than once"):
        sweep.make_cases(base, {"scenario.speed": [9.0]}, ["none", "none"], plant_kind="analytic")


def test_a_grid_key_naming_a_field_the_fault_lacks_is_refused_before_any_case():
    with pytest.raises(ParameterError, match=r"grid key 'fault.amplitude' is invalid: faults\[0\] is a step fault, "
                                             r"which has no 'amplitude'"):
        sweep.make_cases(default_config(), {"fault.amplitude": [0.01]}, ["none"], plant_kind="analytic")
    # Varying the kind too is fine: the bump has a length.
    assert len(sweep.make_cases(default_config(), {"fault.kind": ["bump"], "fault.length": [0.4]}, ["none"])) == 1


def test_a_semicolon_separated_profile_is_refused_with_the_hint(tmp_path, toml):
    (tmp_path / "s.csv").write_text("position_m;offset_m\n8,0\n9,0\n")
    with pytest.raises(ParameterError, match=r"c\.toml: faults\[0\]: .*s\.csv, line 1: header 'position_m;offset_m' "
                                             r"is invalid: allowed position_m,offset_m \(comma-separated"):
        load_config(toml('[[faults]]\nkind = "profile"\nfile = "s.csv"\n'))


def test_a_folder_where_a_result_file_is_expected_is_called_a_folder(tmp_path):
    from hoist_mj.errors import InputFileError
    from hoist_mj.sim.signals import SimResult

    (tmp_path / "run.npz").mkdir()
    with pytest.raises(InputFileError, match=r"run\.npz: is a folder; allowed a \.npz file"):
        SimResult.load(tmp_path / "run.npz")
    with pytest.raises(InputFileError, match=r"gone\.npz: no such file"):
        SimResult.load(tmp_path / "gone.npz")


@pytest.mark.parametrize("argv, needles", [
    (["dataset", "--spec", "x.toml", "--n", "abc"], ["--n", "'abc'", "a whole number"]),
    (["sweep", "--grid", "g.toml", "--workers", "1.5"], ["--workers", "'1.5'", "a whole number"]),
    (["render", "--fps", "fast"], ["--fps", "'fast'", "a number"]),
    (["simulate", "--bogus"], ["unrecognized arguments: --bogus"]),
    (["nosuchcmd"], ["invalid choice: 'nosuchcmd'", "'simulate'"]),
    (["dataset"], ["required", "--spec"]),
])
def test_a_bad_command_line_is_one_line_naming_the_option_and_what_is_allowed(capsys, argv, needles):
    """argparse printed its usage block before the error: several lines, and for a number not what is allowed."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("hoist-mj") and "error:" in err and "--help" in err
    for needle in needles:
        assert needle in err, (needle, err)
