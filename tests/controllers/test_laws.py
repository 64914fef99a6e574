"""Tests of the groundhook, hybrid, clipped-optimal and active-skyhook laws.

Each law is held to hand-computed cases, to the sign convention of the linear
model's own matrices (hoist_mj.model.statespace: δ = S q, container points G q,
generalised damper forces -Sᵀ f), and to a closed-loop run on the analytic
plant against no damper.  The LQR design is checked against the cost it
claims to minimise (a discrete Lyapunov evaluation, independent of the
Riccati solver), the clipping against its truth table with the measured force
from the damper model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from plants import SIDE, make_obs

import controllers
from controllers import Observation
from controllers.active_skyhook import ActiveSkyhook, default_sky_damping
from controllers.clipped_optimal import ClippedOptimal, lqr_gain, observation_map, pose_coordinates
from controllers.groundhook import Groundhook
from controllers.hybrid import HybridSkyGround
from controllers.pid import default_integral_limit
from hoist_mj.model import mr_damper
from hoist_mj.model.config_io import default_config
from hoist_mj.model.statespace import container_point_matrix, deflection_matrix, discretize, state_space
from hoist_mj.sim import loop
from hoist_mj.sim.plant import record_run
from hoist_mj.sim.plants import make_plant
from hoist_mj.studies import metrics


@pytest.fixture(scope="module")
def config():
    return default_config()


@pytest.fixture(scope="module")
def none_rms(config):
    res = loop.run(config, "none", plant_kind="analytic")
    return metrics.acceleration_metrics(res.t, res["acc"], config)["rms"]


def consistent_states(rng, hoist, n):
    """Random (q, q̇) and the observation fields they imply through S and G of the linear model."""
    q = rng.normal(0.0, 0.004, size=(n, 6))
    qd = rng.normal(0.0, 0.03, size=(n, 6))
    S, G = deflection_matrix(hoist), container_point_matrix(hoist)
    v = qd @ G.T
    return q, qd, v, v - qd[:, 2:], q @ S.T, qd @ S.T


def shoe_force(f):
    """Force damper forces f put on each shoe: the shoe rows of -Sᵀ f (hoist-independent signs)."""
    S = deflection_matrix(default_config().hoist)
    return -(S.T @ f)[2:]


# -------------------------------------------------------------------- registry
def test_registry_names_and_actuators(config):
    assert controllers.NAMES == ("none", "passive_off", "passive_on", "skyhook", "groundhook", "hybrid",
                                 "fuzzy_skyhook", "pid", "clipped_optimal", "policy", "active_skyhook")
    for name in controllers.NAMES:
        ctrl = controllers.make(name, config)
        assert ctrl.name == name
        assert ctrl.actuator == ("ideal_force" if name in controllers.IDEAL_FORCE_NAMES
                                 else "none" if name == "none" else "mr_damper")
    assert controllers.Controller.actuator == "mr_damper"


@pytest.mark.parametrize("name, kwargs, match", [
    ("hybrid", {"alpha": 1.5}, r"HybridSkyGround\.alpha = 1.5 is invalid: allowed a number in \[0, 1\]"),
    ("hybrid", {"alpha": float("nan")}, r"HybridSkyGround\.alpha = nan"),
    ("hybrid", {"alpha": "half"}, r"HybridSkyGround\.alpha = 'half'"),
    ("hybrid", {"gain": 0.0}, r"HybridSkyGround\.gain = 0.0 N\*s/m is invalid: allowed a finite number > 0"),
    ("clipped_optimal", {"acc_scale": -0.1}, r"ClippedOptimal\.acc_scale = -0.1 m/s\^2 is invalid"),
    ("clipped_optimal", {"force_scale": float("inf")}, r"ClippedOptimal\.force_scale = inf N is invalid"),
    ("active_skyhook", {"c_sky": -1.0}, r"ActiveSkyhook\.c_sky = -1.0 N\*s/m is invalid"),
    ("active_skyhook", {"force_limit": 0.0}, r"ActiveSkyhook\.force_limit = 0.0 N is invalid"),
    ("groundhook", {"gain": 1.0}, r"controller 'groundhook': bad arguments \['gain'\]"),
])
def test_bad_parameters_are_refused_by_name(name, kwargs, match, config):
    with pytest.raises(ValueError, match=match):
        controllers.make(name, config, **kwargs)


@pytest.mark.parametrize("name", ["groundhook", "hybrid", "clipped_optimal", "active_skyhook"])
def test_deterministic_and_reset(name, config):
    rng = np.random.default_rng(7)
    seq = [make_obs(acc=rng.normal(0, 0.3), v=rng.normal(0, 0.05, 4), vr=rng.normal(0, 0.05, 4),
                    deflection=rng.normal(0, 0.005, 4), deflection_rate=rng.normal(0, 0.05, 4)) for _ in range(40)]
    a, b = controllers.make(name, config), controllers.make(name, config)
    first = np.array([a(o) for o in seq])
    np.testing.assert_array_equal(first, [b(o) for o in seq])
    a.reset()
    np.testing.assert_array_equal(first, [a(o) for o in seq])
    assert first.shape == (40, 4) and first.dtype == float


# ------------------------------------------------------------------ groundhook
@pytest.mark.parametrize("v, vr, on", [
    (0.0, 0.02, True),      # shoe moves at -0.02, damper pushes it at +c*0.02: opposes -> on
    (0.0, -0.02, True),
    (0.05, 0.02, False),    # shoe at +0.03, pushed along +: off
    (0.05, 0.08, True),     # shoe at -0.03, pushed +: on
    (-0.05, -0.08, True),
    (0.02, 0.02, False),    # shoe still: product zero counts as off
    (0.02, 0.0, False),
])
def test_groundhook_hand_cases_same_on_every_shoe(v, vr, on):
    out = Groundhook()(make_obs(v=[v] * 4, vr=[vr] * 4))
    np.testing.assert_array_equal(out, np.full(4, 1.0 if on else 0.0))


def test_groundhook_on_means_damper_takes_power_from_the_shoe(config):
    # Independent of the module's sign reasoning: stroke rates from S, the
    # force on each shoe from -Sᵀ f, power into shoe i = force_i * xdot_i.
    rng = np.random.default_rng(11)
    _, qd, v, vr, _, ddelta = consistent_states(rng, config.hoist, 400)
    law, checked = Groundhook(), 0
    for k in range(len(v)):
        if np.any(np.abs(vr[k]) < 0.005):  # where the tanh term dominates the damper's offset f0
            continue
        on = law(make_obs(v=v[k], vr=vr[k])) == 1.0
        p_full = shoe_force(mr_damper.force(0.0, ddelta[k], np.ones(4))) * qd[k, 2:]
        p_low = shoe_force(mr_damper.force(0.0, ddelta[k], np.zeros(4))) * qd[k, 2:]
        assert np.all(p_full[on] < 0)
        assert np.all(p_low[~on] > 0)
        checked += on.sum()
    assert checked > 100


# ---------------------------------------------------------------------- hybrid
def test_hybrid_hand_case():
    # G = 10000 N s/m, alpha = 0.25.  Shoe by shoe (V, V_r) -> sigma_sky, sigma_gnd, demand F:
    #  1: (0.04, 0.01):  V V_r > 0 -> 0.04;  xdot = 0.03, -xdot V_r < 0 -> 0;  F = 1e4 (0.25*0.04) = 100
    #  2: (0.01, 0.03):  sky 0.01;  xdot = -0.02 -> gnd 0.02;  F = 1e4 (0.0025 + 0.015) = 175
    #  3: (-0.02, 0.01): sky 0;  xdot = -0.03 -> gnd 0.03;  F = 1e4 (0.75*0.03) = 225
    #  4: (0.02, -0.01): sky 0;  xdot = 0.03, -xdot V_r > 0 -> gnd -0.03;  F = -225
    # Damper force f_i = -s_i F: (-100, +175, -225, -225); stroke rate delta_dot = -s_i V_r.
    v, vr = np.array([0.04, 0.01, -0.02, 0.02]), np.array([0.01, 0.03, 0.01, -0.01])
    d, dr = np.array([0.001, -0.002, 0.0, 0.003]), -SIDE * vr
    law = HybridSkyGround(alpha=0.25, gain=1e4)
    out = law(make_obs(v=v, vr=vr, deflection=d, deflection_rate=dr))
    expected_f = np.array([-100.0, 175.0, -225.0, -225.0])
    np.testing.assert_allclose(law.desired_force, expected_f, rtol=1e-12)
    np.testing.assert_allclose(out, mr_damper.inverse_current(expected_f, d, dr), rtol=0, atol=1e-12)
    # The requested force has the sign of the stroke rate (a damper can give it).
    assert np.all(np.sign(law.desired_force) == np.sign(dr))


def test_hybrid_off_where_neither_law_applies():
    # V V_r < 0 (no skyhook) and shoe moving along V_r (no groundhook): exactly 0 A, not the inverse of 0 N.
    v, vr = np.full(4, -0.01), np.full(4, 0.02)  # shoe velocity -0.03: -xdot V_r = 0.0006 > 0 -> groundhook on
    law = HybridSkyGround(alpha=1.0, gain=1e4)    # alpha = 1: groundhook weighted out
    out = law(make_obs(v=v, vr=vr, deflection_rate=-SIDE * vr))
    np.testing.assert_array_equal(out, np.zeros(4))
    np.testing.assert_array_equal(law.desired_force, np.zeros(4))


@pytest.mark.parametrize("alpha, reference", [(1.0, "skyhook"), (0.0, "groundhook")])
def test_hybrid_with_huge_gain_is_the_on_off_law(alpha, reference, config):
    # Every demand beyond the damper's reach saturates to 1 A: the blend's ends
    # are the on-off laws.  At zero stroke, so that the damper force follows the
    # sign of its stroke rate (a large stroke can tip the tanh the other way;
    # then the force request rightly gets another current than the on-off switch).
    rng = np.random.default_rng(5)
    _, _, v, vr, _, ddelta = consistent_states(rng, config.hoist, 300)
    law, ref = HybridSkyGround(alpha=alpha, gain=1e9), controllers.make(reference)
    compared = 0
    for k in range(len(v)):
        if np.any(np.abs(vr[k]) < 0.005) or np.any(np.abs(v[k] - vr[k]) < 0.005):
            continue
        obs = make_obs(v=v[k], vr=vr[k], deflection_rate=ddelta[k])
        np.testing.assert_array_equal(law(obs), ref(obs))
        compared += 1
    assert compared > 50


# ------------------------------------------------------------- clipped optimal
def test_pose_coordinates_invert_the_deflection_map(config):
    S = deflection_matrix(config.hoist)
    T = pose_coordinates(config.hoist)
    # delta = S q with q = Tq [x_c, theta, delta]: the delta columns are the identity, the pose gives none.
    np.testing.assert_allclose(S @ T[:6, :6], np.hstack([np.zeros((4, 2)), np.eye(4)]), atol=1e-15)
    np.testing.assert_array_equal(T[:2, :2], np.eye(2))


def test_design_constants_match_the_linear_model():
    from controllers import clipped_optimal
    from hoist_mj.model import statespace

    assert clipped_optimal.N_Q == statespace.N_Q


def test_observation_map_recovers_generalised_velocities(config):
    rng = np.random.default_rng(3)
    _, qd, v, vr, _, _ = consistent_states(rng, config.hoist, 20)
    M = observation_map(config.hoist)
    np.testing.assert_allclose(np.hstack([v, vr]) @ M.T, qd, atol=1e-15)


def lqr_cost(phi, gu, c, d, rho, k):
    """Infinite-horizon cost of u = -K x from x0 ~ I: trace(P) with P from the closed-loop Lyapunov equation."""
    acl = phi - gu @ k
    ccl = c - d @ k
    qcl = ccl.T @ ccl + rho * rho * k.T @ k
    return float(np.trace(scipy.linalg.solve_discrete_lyapunov(acl.T, qcl)))


def test_lqr_gain_minimises_its_cost(config):
    # The cost evaluated by a Lyapunov solve (not the Riccati solver): every
    # perturbation of the gain costs more.  The relative rise is tiny for a
    # small perturbation (second order), so perturbations of 1-5 % of |K| are used.
    hoist, T, acc_scale, force_scale = config.hoist, config.scenario.control_period, 0.1, 1717.0
    A, B, R = state_space(hoist)
    phi, gu, _, _ = discretize(A, B, R, T)
    c, d = A[6:7], B[6:7]
    rho = acc_scale / force_scale
    k = lqr_gain(hoist, T, acc_scale, force_scale)
    j0 = lqr_cost(phi, gu, c, d, rho, k)
    rng = np.random.default_rng(0)
    for scale in (0.01, 0.05):
        for _ in range(5):
            dk = rng.normal(size=k.shape)
            dk *= scale * np.linalg.norm(k) / np.linalg.norm(dk)
            if np.max(np.abs(np.linalg.eigvals(phi - gu @ (k + dk)))) >= 1:
                continue
            assert lqr_cost(phi, gu, c, d, rho, k + dk) > j0


def test_clipped_optimal_law_is_the_lqr_with_the_pose_zeroed(config):
    # From a consistent state: the law's desired force is -K X' where X' has
    # the same deflections and velocities but x_c = theta = 0 (shoes at s_i delta_i).
    law = ClippedOptimal(config)
    S = deflection_matrix(config.hoist)
    rng = np.random.default_rng(9)
    q, qd, v, vr, delta, ddelta = consistent_states(rng, config.hoist, 10)
    for k in range(10):
        q0 = np.concatenate([[0.0, 0.0], SIDE * delta[k]])
        np.testing.assert_allclose(S @ q0, delta[k], atol=1e-15)
        expected = -law.full_gain @ np.concatenate([q0, qd[k]])
        got = law.desired(make_obs(v=v[k], vr=vr[k], deflection=delta[k], deflection_rate=ddelta[k]))
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
        # What is dropped is exactly the gain on the pose:
        full = -law.full_gain @ np.concatenate([q[k], qd[k]])
        q_pose = np.concatenate([q[k, :2], q[k, 2:] - (SIDE * delta[k])])  # x_i - s_i delta_i = a_i(pose)
        np.testing.assert_allclose(full - got, -law.full_gain[:, :6] @ q_pose, atol=1e-9 * np.abs(full).max())
        np.testing.assert_allclose(full - got, -law.dropped_gain @ q[k, :2], atol=1e-9 * np.abs(full).max())


def test_reduced_law_stabilises_the_linear_model_as_an_active_force(config):
    # The reduced feedback written on the full state through S, G (observation
    # fields of X), applied unclipped: the closed loop must stay stable.
    hoist, T = config.hoist, config.scenario.control_period
    law = ClippedOptimal(config)
    S, G = deflection_matrix(hoist), container_point_matrix(hoist)
    H = np.zeros((12, 12))
    H[0:4, 0:6] = S
    H[4:8, 6:12] = G
    H[8:12, 6:12] = G - np.hstack([np.zeros((4, 2)), np.eye(4)])
    A, B, R = state_space(hoist)
    phi, gu, _, _ = discretize(A, B, R, T)
    radius = np.max(np.abs(np.linalg.eigvals(phi - gu @ (law.gain @ H))))
    open_loop = np.max(np.abs(np.linalg.eigvals(phi)))
    assert radius < 1.0
    assert radius <= open_loop + 1e-12


class FixedDesire(ClippedOptimal):
    """The clipping under test, fed desired forces chosen by the test."""

    wanted = np.zeros(4)

    def desired(self, obs):
        return self.wanted.copy()


def test_dyke_clipping_truth_table(config):
    law = FixedDesire(config)
    d, dr = np.zeros(4), np.full(4, 0.02)
    f0 = mr_damper.force(0.0, 0.02, 0.0)  # every damper at 0 A after reset: +82.4 N
    assert 80 < f0 < 85
    # same sign and larger -> on; same sign but smaller -> off; opposite sign -> off (twice).
    law.wanted = np.array([200.0, 50.0, -200.0, -10.0])
    out = law(make_obs(deflection=d, deflection_rate=dr))
    np.testing.assert_array_equal(out, [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(law.measured_force, np.full(4, f0), rtol=1e-12)
    # Next tick: damper 1 was commanded 1 A, so its measured force is the 1 A force (~919 N).
    f1 = mr_damper.force(0.0, 0.02, 1.0)
    law.wanted = np.array([500.0, 500.0, 500.0, 500.0])
    out = law(make_obs(deflection=d, deflection_rate=dr))
    np.testing.assert_allclose(law.measured_force, [f1, f0, f0, f0], rtol=1e-12)
    np.testing.assert_array_equal(out, [0.0, 1.0, 1.0, 1.0])  # 500 < 919: damper 1 switches off
    law.reset()
    law.wanted = np.array([500.0, 500.0, 500.0, 500.0])
    np.testing.assert_array_equal(law(make_obs(deflection=d, deflection_rate=dr)), np.ones(4))


def test_clipped_optimal_forces_have_the_plant_sign_convention(config):
    # Applied unclipped to the linear model (as an active force), from a state
    # with every buffer deflected, the law's forces lower the summed squared
    # container acceleration below no force; the same forces with the opposite
    # sign raise it.  A law written in the wrong convention would do the reverse.
    hoist, T = config.hoist, config.scenario.control_period
    law = ClippedOptimal(config)
    S, G = deflection_matrix(hoist), container_point_matrix(hoist)
    A, B, R = state_space(hoist)
    phi, gu, _, _ = discretize(A, B, R, T)
    x0 = np.zeros(12)
    x0[2:6] = SIDE * np.array([0.004, 0.003, -0.002, 0.001])  # shoes displaced, container at rest

    def cost(sign):
        x, total = x0.copy(), 0.0
        for _ in range(3000):
            q, qd = x[:6], x[6:]
            v = G @ qd
            u = sign * law.desired(make_obs(v=v, vr=v - qd[2:], deflection=S @ q, deflection_rate=S @ qd))
            total += float((A @ x + B @ u)[6]) ** 2
            x = phi @ x + gu @ u
        return total

    j_law, j_none, j_flipped = cost(1.0), cost(0.0), cost(-1.0)
    assert j_law < 0.5 * j_none
    assert j_flipped > j_none


# -------------------------------------------------------------- active skyhook
def test_active_skyhook_hand_case():
    law = ActiveSkyhook(c_sky=1000.0, force_limit=2000.0)
    out = law(make_obs(v=[0.1, -0.2, 0.3, 5.0]))
    # f_i = -s_i c V_i: (-100, -200, -300, +5000 -> clipped to the 2000 N rating)
    np.testing.assert_allclose(out, [-100.0, -200.0, -300.0, 2000.0], rtol=1e-15)
    assert law.actuator == "ideal_force"


def test_active_skyhook_signs_through_the_linear_model(config):
    # The generalised forces -Sᵀ f of the linear model: the container gets
    # -c sum V_i and the pitch -c sum h_i V_i (h_i shoe heights), for any state.
    h = config.hoist
    law = ActiveSkyhook(c_sky=2e4, force_limit=1e9)
    S, G = deflection_matrix(h), container_point_matrix(h)
    heights = np.array([-h.l_h1, -h.l_h1, h.l_h2, h.l_h2])
    rng = np.random.default_rng(6)
    for _ in range(20):
        qd = rng.normal(0.0, 0.05, 6)
        v = G @ qd
        gen = -S.T @ law(make_obs(v=v))
        assert gen[0] == pytest.approx(-2e4 * v.sum(), rel=1e-12, abs=1e-9)
        assert gen[1] == pytest.approx(-2e4 * (heights * v).sum(), rel=1e-12, abs=1e-9)
        # Power into the container is never positive: it only takes energy from it.
        assert gen[0] * qd[0] + gen[1] * qd[1] <= 0.0


def test_active_skyhook_defaults(config):
    law = ActiveSkyhook(config)
    h = config.hoist
    # Hand estimate of the translation mode: four roller tyres and buffers in
    # series on the container plus shoes; the shoes' partial participation makes
    # it ~0.5 % off the model's mode, hence the 1 % tolerance.
    k_series = 4 * h.k_s * h.k_r / (h.k_s + h.k_r)
    omega = math.sqrt(k_series / (h.m + 4 * h.m_r))
    assert law.c_sky == pytest.approx(2 * (1 / math.sqrt(2)) * h.m * omega / 4, rel=0.01)
    assert default_sky_damping(h) == law.c_sky
    assert law.force_limit == default_integral_limit()


def test_active_skyhook_closed_loop_on_the_analytic_plant(config, none_rms):
    # Today's loop checks currents; the law runs here through the plants' own
    # recording loop with its forces applied as they are.
    law = ActiveSkyhook(config)
    plant = make_plant(config, "analytic")
    rec = record_run(plant, config, lambda k, r: law(Observation.from_readings(r)))
    rms = metrics.acceleration_metrics(rec["t"], rec["acc"], config)["rms"]
    assert rms < 0.5 * none_rms
    assert np.max(np.abs(rec["damper_force"])) <= law.force_limit


# ---------------------------------------------------------- closed-loop smoke
@pytest.mark.parametrize("name", ["groundhook", "hybrid", "clipped_optimal"])
def test_semi_active_laws_reduce_rms_on_the_analytic_plant(name, config, none_rms):
    res = loop.run(config, name, plant_kind="analytic")
    rms = metrics.acceleration_metrics(res.t, res["acc"], config)["rms"]
    assert rms < none_rms
    if name != "hybrid":  # the on-off laws command only 0 or 1 A; the hybrid any current in between
        assert set(np.unique(res["current"])) <= {0.0, 1.0}
