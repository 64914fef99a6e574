"""The MR damper model (docs/paper.md §5) and its inverse."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hoist_mj.model import mr_damper


def test_formula_by_hand_in_mm():
    # 0.1 A, x = 3 mm, v = 10 mm/s, lower branch typed from docs/paper.md §5.
    cur, x, v = 0.1, 3.0, 10.0
    want = ((579.6 * cur + 82.96) * np.tanh(0.1 * v + 0.065 * x) + (3.1 * cur + 0.71) * v + 0.27 * x
            - 19.95 * cur - 11.77)
    assert mr_damper.force(x * 1e-3, v * 1e-3, cur) == pytest.approx(want, rel=1e-12)
    cur = 0.7
    want = ((-719.6 * cur**2 + 1817 * cur - 135.7) * np.tanh(0.075 * v + 0.08 * x)
            + (0.1429 * cur**2 + 2.669 * cur + 0.84) * v + 0.27 * x + 16.28 * cur**2 - 29.55 * cur - 11.67)
    assert mr_damper.force(x * 1e-3, v * 1e-3, cur) == pytest.approx(want, rel=1e-12)


def test_yield_force_continuous_at_branch_point():
    # Yield force f_y = force(tanh -> 1) - viscous - offset; the printed
    # coefficients have 4 significant figures, so the branches meet to 0.05 N
    # (198.88 vs 198.92 N), not exactly.
    lo = 579.6 * 0.2 + 82.96
    big_v = 10.0  # m/s: tanh saturated on both branches
    f_lo = mr_damper.force(0.0, big_v, 0.2)
    f_hi = mr_damper.force(0.0, big_v, np.nextafter(0.2, 1))
    c_lo, c_hi = (3.1 * 0.2 + 0.71) * 1e4, (0.1429 * 0.04 + 2.669 * 0.2 + 0.84) * 1e4
    f0_lo, f0_hi = -19.95 * 0.2 - 11.77, 16.28 * 0.04 - 29.55 * 0.2 - 11.67
    assert f_lo - c_lo - f0_lo == pytest.approx(lo, abs=1e-9)
    assert abs((f_lo - c_lo - f0_lo) - (f_hi - c_hi - f0_hi)) < 0.05


def test_energy_per_cycle_rises_with_current():
    t = np.linspace(0, 0.5, 5001)  # one cycle at 2 Hz
    w = 2 * np.pi * 2.0
    x, v = 0.05 * np.sin(w * t), 0.05 * w * np.cos(w * t)
    energies = [mr_damper.dissipated_energy(x, v, np.full_like(t, i), t) for i in np.linspace(0, 1, 11)]
    assert energies[0] > 0
    assert np.all(np.diff(energies) > 0)


def test_current_outside_range_is_refused_by_name():
    for bad in (-0.01, 1.01, np.nan):
        with pytest.raises(ValueError, match="current"):
            mr_damper.force(0.0, 0.0, bad)
    with pytest.raises(ValueError, match="v = inf m/s"):
        mr_damper.force(0.0, np.inf, 0.5)


def test_inverse_recovers_current_where_invertible_and_force_where_reachable():
    rng = np.random.default_rng(3)
    n = 4000
    current = rng.uniform(0, 1, n)
    x = rng.normal(0, 0.01, n)
    v = rng.normal(0, 0.05, n)
    f = mr_damper.force(x, v, current)
    back = mr_damper.inverse_current(f, x, v)
    inv = mr_damper.is_invertible(x, v)
    assert inv.mean() > 0.5
    assert np.abs(back - current)[inv].max() < 1e-6
    # Every force produced by some current is reachable: the inverse gives it back.
    assert np.abs(mr_damper.force(x, v, back) - f).max() < 1e-6


def test_inverse_saturates_unreachable_forces():
    v = 0.05  # m/s, compression: the force grows with current
    top = mr_damper.force(0.0, v, 1.0)
    bottom = mr_damper.force(0.0, v, 0.0)
    assert mr_damper.inverse_current(top + 1e4, 0.0, v) == 1.0
    assert mr_damper.inverse_current(bottom - 1e4, 0.0, v) == 0.0
    assert mr_damper.inverse_current(mr_damper.force(0.0, -v, 1.0), 0.0, -v) == pytest.approx(1.0, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300),
       st.floats(allow_nan=False, allow_infinity=False, min_value=-1e3, max_value=1e3),
       st.floats(allow_nan=False, allow_infinity=False, min_value=-1e3, max_value=1e3))
def test_inverse_always_finite_in_range(force, x, v):
    i = mr_damper.inverse_current(force, x, v)
    assert np.isfinite(i) and 0.0 <= i <= 1.0


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False),
       st.floats(allow_nan=False, allow_infinity=False),
       st.floats(allow_nan=False, allow_infinity=False))
def test_inverse_finite_for_any_finite_input(force, x, v):
    i = mr_damper.inverse_current(force, x, v)
    assert np.isfinite(i) and 0.0 <= i <= 1.0


def test_inverse_is_vectorized():
    f = np.linspace(-2000, 2000, 50)
    out = mr_damper.inverse_current(f, 0.001, 0.02)
    assert out.shape == (50,) and np.all((out >= 0) & (out <= 1))


def test_scalar_fast_path_equals_vectorized_model():
    rng = np.random.default_rng(5)
    x, v, cur = rng.normal(0, 0.01, 500), rng.normal(0, 0.05, 500), rng.uniform(0, 1, 500)
    cur[:20] = [0.0, 0.2, 1.0, np.nextafter(0.2, 1)] * 5
    fast = np.array([mr_damper.force_scalar(a, b, c) for a, b, c in zip(x, v, cur)])
    # Same sums evaluated in the same order: only round-off may differ.
    np.testing.assert_allclose(fast, mr_damper.force(x, v, cur), rtol=1e-12, atol=1e-9)


def test_scalar_inverse_equals_vectorized_inverse():
    rng = np.random.default_rng(9)
    n = 4000
    x, v = rng.normal(0, 0.01, n), rng.normal(0, 0.05, n)
    f = np.concatenate([rng.normal(0, 800, n // 2), mr_damper.force(x[n // 2:], v[n // 2:],
                                                                     rng.uniform(0, 1, n - n // 2))])
    f[:5] = [1e6, -1e6, 0.0, 198.9, -12.0]
    fast = np.array([mr_damper.inverse_current_scalar(a, b, c) for a, b, c in zip(f.tolist(), x.tolist(),
                                                                                  v.tolist())])
    # Same formulas in the same order: only round-off separates them.
    np.testing.assert_allclose(fast, mr_damper.inverse_current(f, x, v), rtol=0, atol=1e-12)
