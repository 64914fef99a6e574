"""The analytic model against independent derivations (docs/paper.md §2)."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from plants import one_row_config  # written for the one-row plant (tests/plants.py)

from hoist_mj.model.config_io import with_overrides
from hoist_mj.model.guide import SHOE_SIDES, passage_time, shoe_excitation
from hoist_mj.model.params import HoistParams
from hoist_mj.model.statespace import discretize, modal_summary, state_space
from hoist_mj.sim.analytic import AnalyticPlant, simulate


def force_balance(p: HoistParams, X, U, W):
    """Eqs 1-3 and 6 written out term by term, independently of the matrices."""
    x_c, th, x1, x2, x3, x4, v_c, om, v1, v2, v3, v4 = X
    a1 = a2 = x_c - p.l_h1 * th
    a3 = a4 = x_c + p.l_h2 * th
    ad1 = ad2 = v_c - p.l_h1 * om
    ad3 = ad4 = v_c + p.l_h2 * om
    d = [x1 - a1, a2 - x2, x3 - a3, a4 - x4]
    dd = [v1 - ad1, ad2 - v2, v3 - ad3, ad4 - v4]
    F = [p.k_s * d[i] + p.c_s * dd[i] + U[i] for i in range(4)]
    xr, vr = W[:4], W[4:]
    acc_c = (F[0] + F[2] - F[1] - F[3]) / p.m
    acc_th = (-p.l_h1 * (F[0] - F[1]) + p.l_h2 * (F[2] - F[3])) / p.J
    shoes = [x1, x2, x3, x4]
    vs = [v1, v2, v3, v4]
    # Buffer reaction on the shoe: -F on side A (delta grows with x_i), +F on side B.
    reaction = [-F[0], +F[1], -F[2], +F[3]]
    acc_s = [(reaction[i] + p.k_r * (xr[i] - shoes[i]) + p.c_r * (vr[i] - vs[i])) / p.m_r for i in range(4)]
    return np.array([v_c, om, v1, v2, v3, v4, acc_c, acc_th, *acc_s])


def random_params(rng):
    return HoistParams(m=rng.uniform(2e3, 3e4), J=rng.uniform(1e4, 2e5), l_h1=rng.uniform(1, 6),
                       l_h2=rng.uniform(1, 6), m_r=rng.uniform(10, 200), k_r=rng.uniform(1e5, 2e6),
                       c_r=rng.uniform(50, 5e3), k_s=rng.uniform(5e4, 1e6), c_s=rng.uniform(100, 2e4))


def test_matrices_match_hand_expanded_force_balance():
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = random_params(rng)
        A, B, R = state_space(p)
        assert A.shape == (12, 12) and B.shape == (12, 4) and R.shape == (12, 8)
        for _ in range(5):
            X = rng.normal(size=12) * 0.01
            U = rng.normal(size=4) * 500
            W = rng.normal(size=8) * 0.01
            got = A @ X + B @ U + R @ W
            want = force_balance(p, X, U, W)
            # 1e-9 relative: both sides are the same sums in a different order,
            # so only round-off (~1e-15 relative per term) separates them.
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def _undamped_frequencies(p):
    A, _, _ = state_space(HoistParams(**{**p.__dict__, "c_r": 1e-12, "c_s": 1e-12}))
    K = -A[6:, :6]  # M^-1 K
    return np.sort(np.sqrt(np.linalg.eigvals(K).real)) / (2 * np.pi)


def test_translation_and_pitch_decouple_with_symmetric_shoes():
    p = HoistParams(l_h1=3.5, l_h2=3.5)
    A, _, _ = state_space(p)
    # No coupling between x_c and theta in stiffness or damping.
    assert A[6, 1] == pytest.approx(0.0, abs=1e-12) and A[7, 0] == pytest.approx(0.0, abs=1e-12)
    assert A[6, 7] == pytest.approx(0.0, abs=1e-12) and A[7, 6] == pytest.approx(0.0, abs=1e-12)
    # Translation: container m on four parallel chains k_s - m_r - k_r (to the guide)
    # is a two-mass system with mass 4 m_r and springs 4 k_s, 4 k_r.
    M = np.diag([p.m, 4 * p.m_r])
    K = np.array([[4 * p.k_s, -4 * p.k_s], [-4 * p.k_s, 4 * (p.k_s + p.k_r)]])
    closed = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)
    freqs = _undamped_frequencies(p)
    for f in closed:
        assert np.min(np.abs(freqs - f)) / f < 1e-9


def test_modal_summary_labels_translation_lowest():
    modes = modal_summary(one_row_config().hoist)
    assert len(modes) == 6
    assert modes[0].kind == "translation" and modes[1].kind == "pitch"
    assert all(md.kind == "shoes" for md in modes[2:])
    assert all(0 < md.damping_ratio < 1 for md in modes)


def test_default_plant_modes_container_underdamped_shoes_overdamped():
    # The joint fit's buffer damping c_s = 15.9 kN*s/m puts the shoe modes at critical damping
    # or above (reported as zeta = 1, the slower of each real pair); the container's own two
    # modes stay lightly damped.
    modes = modal_summary(HoistParams())
    assert [md.kind for md in modes[:2]] == ["translation", "pitch"]
    assert all(0 < md.damping_ratio < 0.2 for md in modes[:2])
    assert all(md.damping_ratio >= 1.0 - 1e-9 for md in modes[2:])


@pytest.mark.slow
def test_zoh_discretization_matches_runge_kutta():
    """Exact ZOH/FOH stepping against an adaptive RK45 integration of the ODE.

    Inputs: U held per 1 ms tick (a square-ish random sequence), W linear
    between samples of the real roller path over the default step.  RK45 at
    rtol 1e-10 integrates exactly that; agreement to 1e-6 of the signal's
    peak is well above RK45's error and far below any modelling effect.
    """
    cfg = with_overrides(one_row_config(), {"scenario.duration": 1.6})
    A, B, R = state_space(cfg.hoist)
    dt = cfg.scenario.control_period
    n = cfg.scenario.n_ticks
    t = np.arange(n + 1) * dt
    xr, xdr = shoe_excitation(t, cfg.hoist, cfg.scenario)
    W = np.hstack([xr, xdr])
    U = np.repeat(np.random.default_rng(0).normal(0, 300, (n // 50 + 1, 4)), 50, axis=0)[:n + 1]
    Phi, Gu, Gw0, Gw1 = discretize(A, B, R, dt)
    x = np.zeros(12)
    xs = [x]
    for k in range(n):
        x = Phi @ x + Gu @ U[k] + Gw0 @ W[k] + Gw1 @ W[k + 1]
        xs.append(x)
    xs = np.array(xs)

    def rhs(tt, X):
        k = min(int(tt / dt + 1e-9), n - 1)
        s = (tt - k * dt) / dt
        w = (1 - s) * W[k] + s * W[k + 1]
        return A @ X + B @ U[k] + R @ w

    # Integrate tick by tick so RK45 never steps across a discontinuity of U or dW.
    y = np.zeros(12)
    ref = [y]
    for k in range(n):
        sol = scipy.integrate.solve_ivp(rhs, (k * dt, (k + 1) * dt), y, rtol=1e-10, atol=1e-14)
        y = sol.y[:, -1]
        ref.append(y)
    ref = np.array(ref)
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(xs - ref).max(axis=0) <= 1e-6 * scale + 1e-15)


@pytest.mark.slow
def test_container_settles_at_static_offset_after_step():
    """A step h on side A, both A shoes past it: statics gives x_c = h/2, theta = 0.

    By hand: each side-A chain (k_r and k_s in series, k_e = k_r k_s/(k_r+k_s))
    is displaced by h at its guide end; each side-B chain is fixed at 0.  Force
    balance 2 k_e (h - x) = 2 k_e x gives x = h/2, whatever l_h1, l_h2 are,
    and the moments cancel.  Buffer damping raised so the run settles in 25 s.
    """
    h = 0.02
    cfg = with_overrides(one_row_config(), {"scenario.duration": 25.0, "hoist.c_s": 3e4,
                                            "fault.height": h, "hoist.l_h1": 3.0, "hoist.l_h2": 4.5})
    res = simulate(cfg)
    assert SHOE_SIDES[0] == "A"
    assert res["x_c"][-1] == pytest.approx(h / 2, abs=1e-4)
    assert abs(res["theta"][-1]) < 1e-4 / 4.5  # 1e-4 m at the farthest shoe


def test_acceleration_comes_from_state_equation():
    """The recorded acceleration equals d(v_c)/dt of the recorded velocity (central differences)."""
    cfg = with_overrides(one_row_config(), {"scenario.duration": 2.0})
    res = simulate(cfg)
    dt = cfg.scenario.control_period
    fd = (res["v_c"][2:] - res["v_c"][:-2]) / (2 * dt)
    # Central differences err by dt^2/6 * jerk-rate; away from the step edges
    # that is < 1 % of the acceleration's range.
    t = res.t[1:-1]
    t_pass = passage_time(cfg.hoist, cfg.scenario)
    calm = t > t_pass + 0.2
    err = np.abs(fd[calm] - res["acc"][1:-1][calm]).max()
    assert err < 0.01 * np.ptp(res["acc"])


def test_simulation_is_deterministic_and_plant_resets():
    cfg = with_overrides(one_row_config(), {"scenario.duration": 1.0})
    a, b = simulate(cfg), simulate(cfg)
    for k in a.signals:
        np.testing.assert_array_equal(a[k], b[k])
    plant = AnalyticPlant(cfg)
    for _ in range(600):
        plant.advance()
    plant.reset()
    assert plant.time == 0.0 and np.all(plant.x == 0)
