"""The compiled kernels (numba) held to their Python references.

The Python code stays the reference: the damper model's scalar functions
(``hoist_mj.model.mr_damper``) and each controller's ``__call__``.  A kernel
repeats its reference's operations in the same order in float64 (numba keeps
Python's evaluation order without fastmath, and ``math.tanh`` is the C
library's on both sides), so most comparisons below are exact; where the
reference is a differently arranged formula (the vectorized damper model,
the matrix form of the fuzzy centroid) the tolerance says how far round-off
can take the two apart.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import controllers
from controllers import Observation
from controllers.fuzzy_skyhook import FuzzySkyhook, triangles
from controllers.pid import PIDSemiActive
from hoist_mj.model import mr_damper
from hoist_mj.model.config_io import default_config
from hoist_mj.model.guide import shoe_side_signs

kernels = pytest.importorskip("controllers.kernels")
damper_kernels = pytest.importorskip("hoist_mj.kernels.mr_damper")


@pytest.fixture(scope="module")
def coeffs():
    return mr_damper.compiled_coefficients()


def _strokes(rng, n):
    """Strokes (m) and rates (m/s) spanning the tanh's linear part and saturation, with exact zeros."""
    x = np.concatenate([rng.normal(0, 0.004, n), [0.0, 0.0, 1e-9]])
    v = np.concatenate([rng.normal(0, 0.05, n), [0.0, 1e-6, -1e-6]])
    return x, v


# ------------------------------------------------------------------ damper model
def test_force_kernel_is_the_scalar_model_to_the_bit(coeffs):
    rng = np.random.default_rng(0)
    x, v = _strokes(rng, 400)
    for cur in (0.0, 0.05, 0.2, np.nextafter(0.2, 1.0), 0.37, 0.8, 1.0):
        got = [damper_kernels.force(xi, vi, cur, coeffs) for xi, vi in zip(x, v)]
        want = [mr_damper.force_scalar(float(xi), float(vi), cur) for xi, vi in zip(x, v)]
        assert got == want


def test_force_kernel_matches_the_vectorized_model(coeffs):
    # Same formula arranged as polynomials in I and numpy's own tanh: round-off
    # only, a few ulp of the largest term (~1 kN), hence 1e-12 relative.
    rng = np.random.default_rng(1)
    x, v = _strokes(rng, 200)
    cur = rng.uniform(0, 1, len(x))
    got = np.array([damper_kernels.force(a, b, c, coeffs) for a, b, c in zip(x, v, cur)])
    np.testing.assert_allclose(got, mr_damper.force(x, v, cur), rtol=1e-12, atol=1e-9)


def test_inverse_kernel_is_the_scalar_inverse_to_the_bit(coeffs):
    rng = np.random.default_rng(2)
    x, v = _strokes(rng, 300)
    # Reachable requests, requests beyond either end, and ones in the jump at the branch point.
    f = np.concatenate([rng.uniform(-1500, 1500, len(x) - 3), [0.0, 5e4, -5e4]])
    for fi, xi, vi in zip(f, x, v):
        assert damper_kernels.inverse_current(fi, xi, vi, coeffs) == mr_damper.inverse_current_scalar(
            float(fi), float(xi), float(vi))
    at_branch = [mr_damper.force_scalar(1e-3, 0.02, c) for c in (0.2, np.nextafter(0.2, 1.0))]
    for fi in np.linspace(min(at_branch), max(at_branch), 7):
        assert damper_kernels.inverse_current(fi, 1e-3, 0.02, coeffs) == mr_damper.inverse_current_scalar(
            float(fi), 1e-3, 0.02)


def test_coefficients_are_read_from_the_model_module(monkeypatch, coeffs):
    # Data, not compile-time constants: a changed model reaches the cached kernel.
    monkeypatch.setitem(mr_damper.LOWER_BRANCH, "k", 0.5)
    changed = mr_damper.compiled_coefficients()
    assert changed[damper_kernels.LO_K] == 0.5
    want = mr_damper.force_scalar(0.002, 0.01, 0.1)
    assert damper_kernels.force(0.002, 0.01, 0.1, changed) == want
    assert damper_kernels.force(0.002, 0.01, 0.1, coeffs) != want


# ------------------------------------------------------------------------- laws
def _observations(rng, n, hoist=None):
    """Random observations: velocities spanning the fuzzy universes and beyond, strokes, accelerations."""
    out = []
    for k in range(n):
        out.append(Observation(t=k * 1e-3, acc=rng.normal(0, 0.5), v=rng.normal(0, 0.06, 4),
                               vr=rng.normal(0, 0.08, 4), deflection=rng.normal(0, 0.004, 4),
                               deflection_rate=rng.normal(0, 0.05, 4)))
    # Exactly on set peaks, the universe edges and zero.
    z = np.zeros(4)
    out.append(Observation(t=0.0, acc=0.0, v=z, vr=z, deflection=z, deflection_rate=z))
    out.append(Observation(t=0.0, acc=0.0, v=np.array([0.05, -0.1, 0.1, 0.025]),
                           vr=np.array([0.1, 0.2, -0.2, -0.05]), deflection=z, deflection_rate=z))
    return out


def _run_both(ctrl, observations):
    spec = ctrl.kernel()
    assert spec is not None
    step = spec.stepper()
    ctrl.reset()
    got = np.array([step(kernels.observation_array(o)) for o in observations])
    want = np.array([ctrl(o) for o in observations])
    return got, want


@pytest.mark.parametrize("name", [n for n in controllers.NAMES if n not in ("pid", "clipped_optimal")])
def test_law_kernels_equal_the_python_laws_to_the_bit(name):
    ctrl = controllers.make(name, default_config())
    got, want = _run_both(ctrl, _observations(np.random.default_rng(3), 300))
    np.testing.assert_array_equal(got, want)
    assert len(np.unique(want)) > 1 or name.startswith(("none", "passive"))  # the inputs exercise the law


def test_clipped_optimal_kernel_equals_the_python_law():
    """Its desired forces are a (4, 12) product: loops in the kernel, BLAS in Python,
    so they differ by round-off (1e-16 relative), which can flip a clipping decision
    only within that distance of the switching surface: the currents are equal."""
    ctrl = controllers.make("clipped_optimal", default_config())
    got, want = _run_both(ctrl, _observations(np.random.default_rng(9), 400))
    np.testing.assert_array_equal(got, want)
    assert 0.1 < want.mean() < 0.9


@pytest.mark.parametrize("gains", [(1.0, 1.0, 1.0), (2.0, 2.0, 1.0), (3.0, 0.5, 1.2), (0.7, 6.0, 0.8)])
def test_fuzzy_kernel_runs_the_gains_it_is_built_with(gains):
    ctrl = FuzzySkyhook(*gains)
    got, want = _run_both(ctrl, _observations(np.random.default_rng(4), 300))
    np.testing.assert_array_equal(got, want)
    # And not some other law: another gain gives other currents.
    other = FuzzySkyhook(gains[0] * 1.5, gains[1], gains[2]).kernel().stepper()
    obs = _observations(np.random.default_rng(4), 30)
    assert any(not np.array_equal(other(kernels.observation_array(o)), w) for o, w in zip(obs, want))


def test_fuzzy_kernel_runs_other_sets_and_rules():
    """Sets and rules reach the kernel as data: an instance with other peaks and a
    shuffled rule table is held to the vectorized evaluator of the same instance
    (a matrix form of the same centroid: round-off only, 1e-12 A)."""
    ctrl = FuzzySkyhook(1.0, 1.0, 1.0)
    ctrl.v_sets = triangles(np.array([-0.12, -0.08, -0.05, -0.02, 0.0, 0.01, 0.04, 0.09, 0.13]))
    ctrl.vr_sets = triangles(np.linspace(-0.3, 0.3, 9))
    ctrl.i_sets = triangles(np.array([0.0, 0.1, 0.25, 0.5, 0.6, 0.9, 1.0]))
    ctrl.rules = np.random.default_rng(5).permutation(ctrl.rules.ravel()).reshape(ctrl.rules.shape)
    ctrl._prepare_fast()
    step = ctrl.kernel().stepper()
    obs = _observations(np.random.default_rng(6), 300)
    got = np.array([step(kernels.observation_array(o)) for o in obs])
    want = np.array([ctrl.current(o.v, o.vr) for o in obs])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    default = np.array([FuzzySkyhook(1.0, 1.0, 1.0).current(o.v, o.vr) for o in obs])
    assert np.abs(got - default).max() > 0.05  # the other sets matter


def test_fuzzy_kernel_declines_sets_the_exact_evaluator_cannot_read():
    ctrl = FuzzySkyhook()
    ctrl.v_sets = ctrl.v_sets.copy()
    ctrl.v_sets[3, 0] -= 0.01  # a foot that is not the neighbouring peak
    assert ctrl.kernel() is None


@pytest.mark.parametrize("kwargs", [{}, {"kd": 0.0}, {"ki": 0.0}, {"kp": 0.0, "kd": 0.0},
                                    {"integral_limit": 5.0}, {"kp": 900.0, "ki": 4e5, "kd": 3.0}])
def test_pid_kernel_equals_the_python_pid_to_the_bit(kwargs):
    ctrl = PIDSemiActive(default_config(), **kwargs)
    # A correlated acceleration (a random walk), so integral, clamp and derivative all act.
    rng = np.random.default_rng(7)
    obs = _observations(rng, 400)
    acc = np.cumsum(rng.normal(0, 0.2, len(obs)))
    obs = [Observation(t=o.t, acc=a, v=o.v, vr=o.vr, deflection=o.deflection, deflection_rate=o.deflection_rate)
           for o, a in zip(obs, acc)]
    got, want = _run_both(ctrl, obs)
    np.testing.assert_array_equal(got, want)
    assert 0.0 < want.mean() < 1.0


# A reference written from the filtered-derivative equations (Simulink's PID
# block, D N s / (s + N), in its three discretisations), independent of the kernel.
def _reference_pid(acc, kp, ki, kd, T, limit, n_filter, method):
    z = f = 0.0
    prev = None
    out = []
    clamp = (lambda q: min(max(q, -limit / ki), limit / ki)) if ki > 0 else (lambda q: q)
    for e in acc:
        if method == "backward_euler":
            z = clamp(z + T * e)
            z_used = z
        else:
            z_used = z
        if n_filter is None:
            d = 0.0 if prev is None else (e - prev) / T
        elif method == "backward_euler":
            f = (f + n_filter * T * e) / (1.0 + n_filter * T)
            d = n_filter * (e - f)
        else:
            pole = math.exp(-n_filter * T) if method == "zoh" else 1.0 - n_filter * T
            d = n_filter * (e - f)
            f = pole * f + (1.0 - pole) * e
        if method != "backward_euler":
            z = clamp(z + T * e)
        prev = e
        out.append(-(kp * e + ki * z_used + kd * d))
    return np.array(out)


@pytest.mark.parametrize("method", ["zoh", "forward_euler", "backward_euler"])
@pytest.mark.parametrize("n_filter", [None, 100.0, 1500.0])
def test_pid_kernel_filtered_derivative_follows_the_equations(method, n_filter):
    """The kernel's derivative filter and integrator orderings against the equations,
    for gains the Python class may not offer yet: the kernel's four currents must be
    the inverse model's currents for the reference's desired force (same operations
    in the same order, so equal up to the inverse's round-off, 1e-12)."""
    from controllers.kernels import pid as pk

    if method == "forward_euler" and n_filter is not None and n_filter * 1e-3 >= 2:
        pytest.skip("forward Euler filter unstable there (the class refuses it)")
    T, kp, ki, kd, limit = 1e-3, 4200.0, 28200.0, 50.0, 300.0
    rng = np.random.default_rng(8)
    acc = np.cumsum(rng.normal(0, 0.3, 300))
    pole = None
    if n_filter is not None:
        pole = math.exp(-n_filter * T) if method == "zoh" else (
            1.0 - n_filter * T if method == "forward_euler" else 1.0 / (1.0 + n_filter * T))
    params = pk.params(kp, ki, kd, T, limit, n_filter, pole, method == "backward_euler", shoe_side_signs())
    want_u = _reference_pid(acc, kp, ki, kd, T, limit, n_filter, method)
    state = np.zeros(pk.STATE_SIZE)
    obs = np.zeros(kernels.OBS_SIZE)
    obs[kernels.OBS_DEFLECTION_RATE:kernels.OBS_DEFLECTION_RATE + 4] = 0.05
    obs[kernels.OBS_DEFLECTION:kernels.OBS_DEFLECTION + 4] = 0.001
    cmd = np.empty(4)
    side = shoe_side_signs()
    for e, u in zip(acc, want_u):
        obs[kernels.OBS_ACC] = e
        pk.pid(obs, params, state, cmd)
        want = [mr_damper.inverse_current_scalar(float(side[i] * u), 0.001, 0.05) for i in range(4)]
        np.testing.assert_allclose(cmd, want, rtol=1e-12, atol=1e-15)
