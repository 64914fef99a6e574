"""Modes of the assembled MuJoCo plant (from its compiled model) and the physics-step check they set.

Independent witnesses: closed-form frequencies of the mass-spring chains the
model is made of (hand expansions below), with tolerances set by the coupling
each expansion leaves out.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from plants import one_row_config  # written for the one-row plant (tests/plants.py)

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import with_overrides
from hoist_mj.sim import prototype_model
from hoist_mj.sim.modes import MAX_STEP_OMEGA, plant_modes


def _tyre_stiffness(model) -> float:
    return float(model.jnt_stiffness[model.joint("tyre_1").id])


@pytest.mark.parametrize("step", [5e-4, 5e-5])
def test_a_tiny_container_mass_is_refused_at_either_step(step):
    """m = 1e-6 kg: the container on its four buffers rings at sqrt(4 k_s / m) ~ 9.7e5 rad/s, far above any
    shoe mode; the step must resolve it (5.2e-7 s), at 0.5 ms and at 0.05 ms alike."""
    cfg = with_overrides(one_row_config(), {"hoist.m": 1e-6, "scenario.physics_timestep": step})
    with pytest.raises(ParameterError, match=r"physics_timestep = .* s is invalid: allowed <= 5.18e-07 s") as err:
        prototype_model.build_model(cfg)
    assert "the container (100 % of the kinetic energy) on the buffers" in str(err.value)


def test_a_tiny_container_mass_runs_at_a_step_that_resolves_it():
    cfg = with_overrides(one_row_config(), {"hoist.m": 1e-6, "scenario.physics_timestep": 5e-7})
    model = prototype_model.build_model(cfg)
    fastest = plant_modes(model)[-1]
    h = cfg.hoist
    # Hand expansion: the shoes (41 kg) do not follow a 1e-6 kg container: omega^2 = 4 k_s / m, up to
    # terms of relative size m / m_r ~ 1e-8.
    assert fastest.omega == pytest.approx(math.sqrt(4 * h.k_s / h.m), rel=1e-6)
    assert fastest.body == "container" and fastest.springs == ("shoe",)
    assert 5e-7 * fastest.omega <= MAX_STEP_OMEGA


def test_default_plant_fastest_mode_is_the_rim_on_its_tyre_off_the_guide():
    """Hand expansion: rim (roller_mass) on the tyre k_t, on the shoe (m_r - roller_mass) on the buffer k_s,
    the 10 t container as ground: the larger root of m1 m2 w^4 - (k_t (m1 + m2) + k_s m1) w^2 + k_t k_s = 0.
    The container's motion in that mode changes it by ~ m1/m = 1e-4: tolerance 1e-3."""
    cfg = one_row_config()
    model = prototype_model.build_model(cfg)
    fastest = plant_modes(model)[-1]
    h = cfg.hoist
    m1, m2, k_t = h.roller_mass, h.m_r - h.roller_mass, _tyre_stiffness(model)
    a, b, c = m1 * m2, -(k_t * (m1 + m2) + h.k_s * m1), k_t * h.k_s
    w2 = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert fastest.omega == pytest.approx(math.sqrt(w2), rel=1e-3)
    assert fastest.body == "roller" and not fastest.rollers_on_guides
    assert cfg.scenario.physics_timestep * fastest.omega < MAX_STEP_OMEGA  # the default runs


def test_shoe_modes_with_rollers_on_their_guides():
    """Two combinations of the four shoes exert no net force or moment on the container, so it stays still:
    each shoe between its buffer and its (rigidly held) rim's tyre, omega^2 = (k_s + k_t) / (m_r - roller_mass),
    exactly (round-off of the differenced stiffness: 1e-6)."""
    cfg = one_row_config()
    model = prototype_model.build_model(cfg)
    h = cfg.hoist
    expected = math.sqrt((h.k_s + _tyre_stiffness(model)) / (h.m_r - h.roller_mass))
    on = np.array([m.omega for m in plant_modes(model) if m.rollers_on_guides])
    assert np.sum(np.isclose(on, expected, rtol=1e-6)) == 2
    # The container's own modes on its guides: the two slowest non-zero ones, around 1 and 1.6 Hz.
    slow = sorted(m.frequency_hz for m in plant_modes(model) if m.rollers_on_guides and m.omega > 1.0)[:2]
    assert 0.9 < slow[0] < 1.0 and 1.5 < slow[1] < 1.7


def test_a_coarse_step_names_the_step_and_the_rim():
    with pytest.raises(ParameterError, match=r"physics_timestep = 0.004 s with HoistParams.roller_mass = 1.0 kg"):
        prototype_model.build_model(with_overrides(one_row_config(), {"scenario.physics_timestep": 0.004,
                                                                      "scenario.control_period": 0.004}))
