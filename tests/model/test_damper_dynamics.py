"""Tests of the damper lag (hoist_mj.model.damper_dynamics) against closed forms and a second integrator.

The lag is solved exactly per period, so its step responses must match the
closed forms ``1 - exp(-t/τ)`` (state) and their period means to round-off
(1e-12); against a fine explicit integration of the ODE the tolerance is that
integrator's own error.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hoist_mj.model.damper_dynamics import REALISTIC_TIME_CONSTANT, DamperDynamicsParams, DamperLag

T = 1e-3


def test_ideal_is_identity_bit_for_bit():
    lag = DamperLag(DamperDynamicsParams(), T)
    assert lag.ideal and DamperDynamicsParams().ideal
    rng = np.random.default_rng(0)
    for _ in range(200):
        cmd = rng.uniform(0.0, 1.0, 4)
        out = lag.step(cmd)
        np.testing.assert_array_equal(out, cmd)
    np.testing.assert_array_equal(lag.state, cmd)


@pytest.mark.parametrize("tau", [0.0005, 0.02, 0.1])
def test_step_up_matches_closed_form(tau):
    lag = DamperLag(DamperDynamicsParams(tau, 3 * tau), T)
    n = round(5 * tau / T) + 5
    k = np.arange(n)
    applied = np.array([lag.step(np.ones(4))[0] for _ in range(n)])
    # Period k covers [kT, (k+1)T): its mean of 1 - exp(-t/τ) is 1 - (τ/T) e^{-kT/τ} (1 - e^{-T/τ}).
    mean = 1.0 - (tau / T) * np.exp(-k * T / tau) * (1.0 - math.exp(-T / tau))
    np.testing.assert_allclose(applied, mean, rtol=0, atol=1e-12)
    assert lag.state[0] == pytest.approx(1.0 - math.exp(-n * T / tau), abs=1e-12)


def test_step_down_uses_its_own_time_constant():
    tau_up, tau_down = 0.005, 0.03
    lag = DamperLag(DamperDynamicsParams(tau_up, tau_down), T)
    for _ in range(400):  # charge fully (0.4 s = 80 tau_up)
        lag.step(np.ones(4))
    assert lag.state[0] == pytest.approx(1.0, abs=1e-15)
    states = []
    for _ in range(60):
        lag.step(np.zeros(4))
        states.append(lag.state[0])
    t = T * np.arange(1, 61)
    np.testing.assert_allclose(states, np.exp(-t / tau_down), rtol=1e-12)


def test_mixed_directions_per_damper():
    lag = DamperLag(DamperDynamicsParams(0.01, 0.04), T)
    lag.step(np.array([1.0, 1.0, 0.0, 0.0]))
    out = lag.step(np.array([1.0, 0.0, 1.0, 0.0]))
    a_up, a_dn = math.exp(-T / 0.01), math.exp(-T / 0.04)
    y = 1.0 - a_up  # dampers 1 and 2 after one period at 1 A
    b_up, b_dn = 0.01 / T * (1 - a_up), 0.04 / T * (1 - a_dn)
    np.testing.assert_allclose(out, [1.0 + (y - 1.0) * b_up, y * b_dn, 1.0 - b_up, 0.0], rtol=1e-13)
    np.testing.assert_allclose(lag.state, [1.0 + (y - 1.0) * a_up, y * a_dn, 1.0 - a_up, 0.0], rtol=1e-13)


@pytest.mark.slow
def test_random_commands_match_a_fine_integration():
    # Second integrator: classical RK4 with 200 substeps per period on the
    # piecewise ODE (direction chosen per stage, so a crossing would show),
    # augmented with z' = y for the period's integral.  RK4's error at h = 5 us
    # on tau >= 3 ms is ~(h/tau)^4 ~ 1e-11; the tolerance is 1e-9.
    tau_up, tau_down = 0.003, 0.012
    lag = DamperLag(DamperDynamicsParams(tau_up, tau_down), T)
    rng = np.random.default_rng(1)
    cmds = rng.choice([0.0, 0.3, 1.0], size=(300, 4))
    y = np.zeros(4)
    sub = 200
    h = T / sub

    def f(y, c):
        tau = np.where(c > y, tau_up, tau_down)
        return (c - y) / tau

    for c in cmds:
        out = lag.step(c)
        z = np.zeros(4)
        for _ in range(sub):
            k1 = f(y, c)
            y2 = y + 0.5 * h * k1
            k2 = f(y2, c)
            y3 = y + 0.5 * h * k2
            k3 = f(y3, c)
            y4 = y + h * k3
            k4 = f(y4, c)
            z += h / 6 * (y + 2 * y2 + 2 * y3 + y4)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        np.testing.assert_allclose(out, z / T, rtol=0, atol=1e-9)
        np.testing.assert_allclose(lag.state, y, rtol=0, atol=1e-9)


def test_reset_returns_to_zero_current():
    lag = DamperLag(DamperDynamicsParams(0.01, 0.01), T)
    first = [lag.step(np.ones(4)).copy() for _ in range(5)]
    lag.reset()
    np.testing.assert_array_equal(lag.state, np.zeros(4))
    np.testing.assert_array_equal(first, [lag.step(np.ones(4)) for _ in range(5)])


def test_realistic_defaults_and_metadata():
    p = DamperDynamicsParams.realistic()
    assert p.time_constant_up == p.time_constant_down == REALISTIC_TIME_CONSTANT == 0.02
    assert not p.ideal
    for f in dataclasses.fields(DamperDynamicsParams):
        assert f.metadata["unit"] == "s" and f.metadata["doc"] and f.metadata["check"] == "nonnegative"


@pytest.mark.parametrize("kwargs, match", [
    ({"time_constant_up": -0.01}, (r"DamperDynamicsParams\.time_constant_up = -0\.01 s is invalid: "
                                   r"allowed a finite number >= 0")),
    ({"time_constant_down": float("nan")}, r"DamperDynamicsParams\.time_constant_down = nan s is invalid"),
    ({"time_constant_up": "fast"}, r"DamperDynamicsParams\.time_constant_up = 'fast' s is invalid"),
])
def test_bad_parameters_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DamperDynamicsParams(**kwargs)


@pytest.mark.parametrize("period", [0.0, -1e-3, float("inf")])
def test_bad_control_period_refused(period):
    with pytest.raises(ValueError, match=r"DamperLag\.control_period = .* s is invalid: allowed a finite number > 0"):
        DamperLag(DamperDynamicsParams(), period)
