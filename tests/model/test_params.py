"""Parameter objects: validation messages, TOML in and out."""

import dataclasses
import math

import pytest

from hoist_mj.model.config_io import (
    config_from_dict,
    config_to_toml,
    default_config,
    load_config,
    save_config,
    with_overrides,
)
from hoist_mj.model.params import GuideFault, HoistParams, Scenario


def _numeric_fields(cls):
    return [f for f in dataclasses.fields(cls) if f.metadata.get("check") in ("positive", "nonnegative", "any")]


@pytest.mark.parametrize("cls", [HoistParams, GuideFault, Scenario])
def test_every_numeric_field_refuses_bad_values_by_name(cls):
    for f in _numeric_fields(cls):
        bads = [math.nan, math.inf, "x"]
        if f.metadata["check"] == "positive":
            bads += [0.0, -1.0]
        elif f.metadata["check"] == "nonnegative":
            bads += [-1.0]
        for bad in bads:
            with pytest.raises(ValueError) as exc:
                cls(**{f.name: bad})
            msg = str(exc.value)
            assert f"{cls.__name__}.{f.name} = " in msg and "allowed" in msg
            unit = f.metadata["unit"]
            if unit != "-":
                assert unit in msg


def test_geometry_and_choice_checks():
    with pytest.raises(ValueError, match="guide_span"):
        HoistParams(guide_span=1.6)  # no room for the rollers beside a 1.5 m container
    with pytest.raises(ValueError, match="side"):
        GuideFault(side="C")
    with pytest.raises(ValueError, match=r"\[fault\].kind = 'bumpy' is invalid: allowed one of"):
        config_from_dict({"fault": {"kind": "bumpy"}})
    with pytest.raises(ValueError, match="physics_timestep"):
        Scenario(physics_timestep=0.0003)
    with pytest.raises(ValueError, match=r"faults\[0\] \(step\): Step.height = 0.2 m"):
        with_overrides(default_config(), {"fault.height": 0.2})
    # A step between the rollers at t = 0 is met by the lower ones (both plants start at rest on the faces
    # under them); one below every roller is never met.
    with_overrides(default_config(), {"fault.position": 1.0})
    with pytest.raises(ValueError, match=r"faults\[0\] \(step\): Step.position puts the fault from -10.0 to -10.0 m, "
                                         r"below the lower rollers"):
        with_overrides(default_config(), {"fault.position": -10.0})


def test_toml_round_trip(tmp_path):
    cfg = with_overrides(default_config(), {"hoist.m": 12345.0, "fault.side": "B", "fault.height": -0.01,
                                            "scenario.speed": 6.5})
    path = tmp_path / "c.toml"
    save_config(cfg, path)
    assert load_config(path) == cfg
    assert "m = 12345.0  # kg" in config_to_toml(cfg)


def test_partial_file_takes_defaults(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[scenario]\nspeed = 6\n[hoist]\nm = 15000\n")
    cfg = load_config(path)
    assert cfg.scenario.speed == 6.0 and cfg.hoist.m == 15000.0
    assert cfg.hoist.k_r == HoistParams().k_r and cfg.faults == (GuideFault(),)
    assert cfg.scenario.faults is cfg.faults


def test_unknown_key_and_section_refused_by_name(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[hoist]\nmass = 1.0\n")
    with pytest.raises(ValueError, match="'mass'"):
        load_config(path)
    path.write_text("[hoists]\nm = 1.0\n")
    with pytest.raises(ValueError, match="'hoists'"):
        load_config(path)
    with pytest.raises(FileNotFoundError):
        load_config(tmp_path / "missing.toml")


def test_every_field_documented_with_unit():
    for cls in (HoistParams, GuideFault, Scenario):
        for f in dataclasses.fields(cls):
            assert f.metadata.get("unit") and f.metadata.get("doc"), f.name


def test_duration_must_be_whole_periods_and_bounded():
    with pytest.raises(ValueError, match="Scenario.duration = 0.0015 s .*whole number of control periods"):
        Scenario(duration=0.0015)
    with pytest.raises(ValueError, match="Scenario.duration = 1000000000.0 s .*at most 1,000,000"):
        Scenario(duration=1e9)
    assert Scenario(duration=2.5).n_ticks == 2500


def test_config_with_two_different_faults_is_refused():
    from hoist_mj.model.params import Config, check_config

    hoist = HoistParams()
    with pytest.raises(ValueError, match="Config.faults"):
        check_config(Config(hoist, (GuideFault(height=0.01),), Scenario()))
