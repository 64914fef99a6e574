"""Hostile inputs to the Gymnasium environment: every bad action, seed, option, keyword or file is refused in
one line naming it (never a silent clip, a NaN in the plant or a traceback from deep inside)."""

from __future__ import annotations

import numpy as np
import pytest

from hoist_mj.envs import FaultDistribution, SemiActiveEnv
from hoist_mj.errors import ControllerError, InputFileError, ParameterError

SCEN = """
[train.step]
scenario = { duration = 2.5 }
[heldout.other]
scenario = { duration = 2.5, speed = 7.0 }
"""


@pytest.fixture(scope="module")
def scen(tmp_path_factory):
    f = tmp_path_factory.mktemp("hostile_env") / "scen.toml"
    f.write_text(SCEN, encoding="utf-8")
    return f


@pytest.fixture(scope="module")
def env(scen):
    e = SemiActiveEnv(scenarios=scen, plant_kind="analytic")
    yield e
    e.close()


@pytest.mark.parametrize("action, match", [
    ([0.5, np.nan, 0.5, 0.5], r"returned currents \[0.5, nan, 0.5, 0.5\] A: allowed finite values in \[0.0, 1.0\] A"),
    ([0.5, 0.5, 0.5, np.inf], r"allowed finite values in \[0.0, 1.0\] A"),
    ([1.5, 0.5, 0.5, 0.5], r"returned currents \[1.5, 0.5, 0.5, 0.5\] A"),
    ([-0.1, 0.0, 0.0, 0.0], r"returned currents \[-0.1, 0.0, 0.0, 0.0\] A"),
    ([0.5, 0.5, 0.5], r"returned shape \(3,\): allowed shape \(4,\), one current in A per shoe"),
    (np.zeros((2, 4)), r"returned shape \(2, 4\)"),
    ("full", r"returned 'full': allowed four currents in A"),
    (None, r"returned shape \(\)"),
])
def test_a_bad_action_is_refused_naming_the_tick_and_never_clipped(env, action, match):
    env.reset(seed=0)
    env.step(np.zeros(4))
    with pytest.raises(ControllerError, match=match) as err:
        env.step(action)
    assert "SemiActiveEnv action" in str(err.value) and "at tick 1 " in str(err.value)
    # The refused action changed nothing: the episode goes on from the same tick.
    obs, *_ = env.step(np.zeros(4))
    assert obs[0] == pytest.approx(0.002)


def test_float32_actions_at_the_bounds_are_accepted(env):
    env.reset(seed=0)
    obs, reward, *_ = env.step(np.array([0.0, 1.0, 1.0, 0.0], dtype=np.float32))
    assert np.isfinite(reward)


@pytest.mark.parametrize("seed", [1.5, "3", -1, True, [1], np.float64(2.0)])
def test_a_seed_that_is_not_a_nonnegative_integer_is_refused(env, seed):
    with pytest.raises(ParameterError, match=r"reset: seed = .* is invalid: allowed None or an integer >= 0"):
        env.reset(seed=seed)


def test_numpy_integer_seeds_are_accepted(env):
    a, _ = env.reset(seed=np.int64(4))
    b, _ = env.reset(seed=4)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("options, match", [
    ({"scenario": "heldout_one"}, r"options=\{'scenario': 'heldout_one'\}\) is invalid: allowed 'step'"),
    ({"scenario": "other"}, r"allowed 'step'"),  # a held-out scenario is not in the train set
    ({"scenrio": "step"}, r"unknown option\(s\) 'scenrio': allowed 'scenario'"),
    ("step", r"options = 'step' is invalid: allowed None or a dict"),
])
def test_bad_reset_options_are_refused(env, options, match):
    with pytest.raises(ParameterError, match=match):
        env.reset(options=options)


def test_step_before_reset_and_after_the_end_are_refused(scen):
    e = SemiActiveEnv(scenarios=scen, plant_kind="analytic")
    with pytest.raises(ParameterError, match="call reset\\(\\) first"):
        e.step(np.zeros(4))
    e.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, info = e.step(np.zeros(4))
        done = term or trunc
    assert trunc and "score" in info
    with pytest.raises(ParameterError, match="the episode has not started or has ended"):
        e.step(np.zeros(4))


@pytest.mark.parametrize("kwargs, error, match", [
    ({"scenarios": "no/such/file.toml"}, InputFileError, r"no/such/file.toml"),
    ({"hardware": "realstic"}, ParameterError, r"hardware = 'realstic' is invalid: allowed one of 'ideal', "
                                               r"'realistic' or a dict"),
    ({"hardware": {"damper": {"time_constant_up": -1.0}}}, ParameterError,
     r"DamperDynamicsParams.time_constant_up = -1.0 s is invalid"),
    ({"hardware": {"sensor": {"acc_noise": 0.1}}}, ParameterError, r"sensor"),
    ({"plant_kind": "adams"}, ParameterError, r"plant = 'adams' is invalid: allowed one of prototype, analytic"),
    ({"role": "test"}, ParameterError, r"SemiActiveEnv.role = 'test' is invalid: allowed one of 'train', 'heldout'"),
    ({"reward": "rms"}, ParameterError, r"SemiActiveEnv.reward = 'rms' is invalid: allowed one of 'score', 'squared'"),
    ({"energy_penalty": -1.0}, ParameterError, r"SemiActiveEnv.energy_penalty = -1.0 per J is invalid"),
    ({"chatter_penalty": float("nan")}, ParameterError, r"SemiActiveEnv.chatter_penalty = nan per A/s"),
    ({"failure_penalty": "big"}, ParameterError, r"SemiActiveEnv.failure_penalty = 'big' is invalid"),
    ({"render_mode": "human"}, ParameterError, r"render_mode = 'human' is invalid: allowed None or 'rgb_array'"),
    ({"render_mode": "rgb_array", "plant_kind": "analytic"}, ParameterError, r"needs plant_kind = 'prototype'"),
    ({"render_mode": "rgb_array", "camera": "roof"}, ParameterError, r"camera = 'roof' is invalid"),
    ({"render_mode": "rgb_array", "render_width": 0}, ParameterError, r"render_width = 0 px is invalid"),
    ({"randomize_noise": "yes"}, ParameterError, r"randomize_noise = 'yes' is invalid"),
    ({"faults": FaultDistribution(), "scenarios": "x.toml"}, ParameterError, r"not both"),
    ({"faults": {"size": (0.02, 0.01)}}, ParameterError, r"FaultDistribution.size = \(0.02, 0.01\) m is invalid"),
    ({"faults": {"kinds": ("gap",)}}, ParameterError, r"FaultDistribution.kinds = \('gap',\) is invalid"),
    ({"faults": {"hieght": (0.01, 0.02)}}, ParameterError, r"unknown field\(s\) 'hieght'"),
    ({"faults": "steps"}, ParameterError, r"SemiActiveEnv.faults = 'steps' is invalid"),
    ({"config": 3}, ParameterError, r"SemiActiveEnv.config = 3 is invalid"),
])
def test_bad_constructor_arguments_are_refused_in_one_line(kwargs, error, match):
    with pytest.raises(error, match=match) as err:
        SemiActiveEnv(**kwargs)
    assert "\n" not in str(err.value)


def test_a_malformed_scenario_file_is_refused(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[train.a]\nscenario = { duration = 2.5 \n", encoding="utf-8")
    with pytest.raises(ParameterError, match="bad.toml"):
        SemiActiveEnv(scenarios=f)
    f.write_text("[heldout.a]\nscenario = { duration = 2.5 }\n", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"\[train\] needs at least one scenario"):
        SemiActiveEnv(scenarios=f)


def test_a_relative_scenario_path_from_another_folder(scen, monkeypatch, tmp_path):
    monkeypatch.chdir(scen.parent)
    e = SemiActiveEnv(scenarios=scen.name, plant_kind="analytic")
    monkeypatch.chdir(tmp_path)  # a later reset does not read the file again
    obs, info = e.reset(seed=0)
    assert info["scenario"] == "step"


def test_a_scenario_too_short_for_the_window_is_refused(tmp_path):
    f = tmp_path / "short.toml"
    f.write_text("[train.a]\nscenario = { duration = 0.5 }\n[heldout.b]\nscenario = { duration = 2.5 }\n",
                 encoding="utf-8")
    # Refused when the scenario file is read (the benchmark's own check), before any episode.
    with pytest.raises(ParameterError, match=r"short.toml: scenario \[train.a\]: scenario.duration = 0.5 s is "
                                             "invalid: the post-passage window starts"):
        SemiActiveEnv(scenarios=f, plant_kind="analytic").reset(seed=0)
