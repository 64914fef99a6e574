"""Sensitivity on every fault kind: the fault's size parameter follows its kind (bend: amplitude, gap: width, ...),
a surveyed profile has none (said so), and no fault or a fault of zero size is refused with the reason."""

from __future__ import annotations

from pathlib import Path

import pytest
from hostile_inputs import NO_FAULT, ZERO_STEP

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import load_config, with_overrides
from hoist_mj.studies import sensitivity
from hoist_mj.studies.sweep import ExecutorSpec

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "faults"


@pytest.mark.parametrize("kind, size", [("step", "step_height"), ("bump", "bump_height"), ("ramp", "ramp_height"),
                                        ("bend", "bend_amplitude"), ("gap", "gap_width"), ("random", "random_rms"),
                                        ("profile", None)])
def test_the_fault_size_parameter_follows_the_first_faults_kind(kind, size):
    cfg = load_config(EXAMPLES / f"{kind}.toml")
    names = list(sensitivity.parameters_for(cfg))
    assert names == [n if n != "step_height" else size for n in sensitivity.PARAMETERS if n != "step_height"
                     or size is not None]
    cases, per = sensitivity.make_cases(cfg)  # no AttributeError for any shipped example
    if size is None:
        assert "no one size parameter" in sensitivity.fault_size_note(cfg)
    else:
        value = sensitivity.default_value(cfg, size)
        assert [v for v, _ in per[size]] == pytest.approx([value * f for f in sensitivity.FACTORS])


@pytest.mark.parametrize("text, match", [(NO_FAULT, "the config has no fault"),
                                         (ZERO_STEP, r"faults\[0\] \(step\) height = 0.0 m is invalid")])
def test_no_fault_or_a_zero_size_is_refused_with_the_reason(toml, text, match):
    with pytest.raises(ParameterError, match=match):
        sensitivity.make_cases(load_config(toml(text)))


def test_bend_amplitude_elasticity_is_one_on_the_linear_model(tmp_path):
    # A 5 m bend's face curves over a radius L^2 / (pi^2 a) = 317 m >> the roller's: the roller centres follow
    # the face to second order, R (pi a / L)^2 / 2 ~ 1e-6 m (~2e-4 of the 8 mm amplitude), so the excitation
    # and the linear model's response scale with the amplitude: E = 1 within 1e-3.
    cfg = with_overrides(load_config(EXAMPLES / "bend.toml"), {"scenario.duration": 3.0})
    res = sensitivity.run_sensitivity(cfg, tmp_path, parameters=["bend_amplitude"], factors=(0.9, 1.0, 1.1),
                                      plant_kind="analytic", spec=ExecutorSpec(workers=1), show_progress=False)
    entry = res.table["bend_amplitude"]
    assert entry["key"] == "faults.0.amplitude" and entry["unit"] == "m"
    assert entry["elasticity"] == pytest.approx(1.0, abs=1e-3)
    assert res.context["envelope_climb_s"] is None  # the step's sqrt(2 R h) / v has no meaning here


@pytest.mark.parametrize("names, match", [(["m", "m"], "named more than once"), (["step_height"], "bend_amplitude"),
                                          ([], "non-empty subset")])
def test_a_bad_parameter_list_is_refused_naming_what_this_config_allows(names, match):
    with pytest.raises(ParameterError, match=match):
        sensitivity.make_cases(load_config(EXAMPLES / "bend.toml"), names)
