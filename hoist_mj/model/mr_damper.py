"""The MR damper: the paper's hyperbolic-tangent model (eq 11, Table 3) and its inverse.

Interface units are SI: stroke ``x`` (m), stroke velocity ``v`` (m/s),
current ``I`` (A), force (N).  The identified coefficients (docs/paper.md §5)
only make physical sense with stroke in **mm** and velocity in **mm/s** (then
they describe a ~1 kN damper whose tanh saturates near 20-30 mm/s), so the
conversion to mm happens inside this module and nowhere else.

Two branches, each ``f = f_y tanh(a1 v + a2 x) + c v + k x + f0``:

=============  ==============================  =====  =====  =====================  =====  ==========================
branch         f_y (N)                         a1     a2     c (N s/mm)             k      f0 (N)
=============  ==============================  =====  =====  =====================  =====  ==========================
0 <= I <= 0.2  579.6 I + 82.96                 0.1    0.065  3.1 I + 0.71           0.27   -19.95 I - 11.77
0.2 < I <= 1   -719.6 I^2 + 1817 I - 135.7     0.075  0.08   0.1429 I^2+2.669 I+.84 0.27   16.28 I^2 - 29.55 I - 11.67
=============  ==============================  =====  =====  =====================  =====  ==========================

The stroke is the buffer deflection delta_i and its rate (docs/paper.md §2, + in
compression), so a positive force pushes shoe and container apart and the
damper resists d(delta)/dt.
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.errors import ParameterError

I_MIN = 0.0  # A
I_MAX = 1.0  # A
I_BRANCH = 0.2  # A, where the identified coefficients switch branch

#: The coefficients read stroke in mm and rate in mm/s: m -> mm.
M_TO_MM = 1e3

# The identified coefficients, public: the compiled model gets them from here (compiled_coefficients).
#: Lower branch (0 <= I <= 0.2): every coefficient is linear in I, (I, 1).
LOWER_BRANCH = dict(fy=(579.6, 82.96), a1=0.1, a2=0.065, c=(3.1, 0.71), k=0.27, f0=(-19.95, -11.77))
#: Upper branch (0.2 < I <= 1): quadratic in I, coefficients (I^2, I, 1).
UPPER_BRANCH = dict(fy=(-719.6, 1817.0, -135.7), a1=0.075, a2=0.08, c=(0.1429, 2.669, 0.84), k=0.27,
                    f0=(16.28, -29.55, -11.67))


def compiled_coefficients() -> np.ndarray:
    """These coefficients as the compiled damper kernels read them (:func:`hoist_mj.kernels.mr_damper.coefficients`)."""
    from hoist_mj.kernels.mr_damper import coefficients

    return coefficients(LOWER_BRANCH, UPPER_BRANCH, I_MIN, I_BRANCH, I_MAX, M_TO_MM)


def _check_finite(name: str, value: np.ndarray, unit: str) -> None:
    if not np.all(np.isfinite(value)):
        bad = np.asarray(value)[~np.isfinite(value)].ravel()[0]
        raise ParameterError(f"mr_damper: {name} = {bad} {unit} is invalid: allowed any finite number")


def _check_current(current: np.ndarray) -> None:
    _check_finite("current", current, "A")
    outside = (current < I_MIN) | (current > I_MAX)
    if np.any(outside):
        bad = current[outside].ravel()[0]
        raise ParameterError(
            f"mr_damper: current = {bad} A is invalid: allowed {I_MIN} <= current <= {I_MAX} A "
            "(controllers saturate their command; the damper model does not clip)")


def _branch_terms(x_mm, v_mm):
    """Per-branch pieces of the force, as polynomials in I.

    Returns, for each branch, (p_fy_tanh, p_rest): the force is
    ``tanh_term * fy(I) + c(I) * v + k x + f0(I)``, written as one polynomial
    in I whose coefficients depend on (x, v).
    """
    t_lo = np.tanh(LOWER_BRANCH["a1"] * v_mm + LOWER_BRANCH["a2"] * x_mm)
    t_hi = np.tanh(UPPER_BRANCH["a1"] * v_mm + UPPER_BRANCH["a2"] * x_mm)
    # Lower: f = (579.6 t + 3.1 v - 19.95) I + (82.96 t + 0.71 v + 0.27 x - 11.77)
    lo1 = LOWER_BRANCH["fy"][0] * t_lo + LOWER_BRANCH["c"][0] * v_mm + LOWER_BRANCH["f0"][0]
    lo0 = LOWER_BRANCH["fy"][1] * t_lo + LOWER_BRANCH["c"][1] * v_mm + LOWER_BRANCH["k"] * x_mm + LOWER_BRANCH["f0"][1]
    # Upper: f = q2 I^2 + q1 I + q0
    hi2 = UPPER_BRANCH["fy"][0] * t_hi + UPPER_BRANCH["c"][0] * v_mm + UPPER_BRANCH["f0"][0]
    hi1 = UPPER_BRANCH["fy"][1] * t_hi + UPPER_BRANCH["c"][1] * v_mm + UPPER_BRANCH["f0"][1]
    hi0 = UPPER_BRANCH["fy"][2] * t_hi + UPPER_BRANCH["c"][2] * v_mm + UPPER_BRANCH["k"] * x_mm + UPPER_BRANCH["f0"][2]
    return (lo1, lo0), (hi2, hi1, hi0)


def force(x, v, current):
    """Damper force (N) at stroke ``x`` (m), stroke velocity ``v`` (m/s) and ``current`` (A).

    Vectorized over broadcastable arrays; returns a float for scalar inputs.
    A current outside [0, 1] A raises ``ParameterError`` (a ``ValueError``) (it is the controller's
    job to saturate).
    """
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    current = np.asarray(current, dtype=float)
    _check_finite("x", x, "m")
    _check_finite("v", v, "m/s")
    _check_current(current)
    x_mm, v_mm = x * M_TO_MM, v * M_TO_MM
    (lo1, lo0), (hi2, hi1, hi0) = _branch_terms(x_mm, v_mm)
    f_lo = lo1 * current + lo0
    f_hi = (hi2 * current + hi1) * current + hi0
    f = np.where(current <= I_BRANCH, f_lo, f_hi)
    return f.item() if f.ndim == 0 else f


def force_range(x, v):
    """(min, max) force (N) the damper can give at (x, v) over 0 <= I <= 1 A."""
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    x_mm, v_mm = x * M_TO_MM, v * M_TO_MM
    (lo1, lo0), (hi2, hi1, hi0) = _branch_terms(x_mm, v_mm)
    cands = [lo0, lo1 * I_BRANCH + lo0, (hi2 + hi1) + hi0]
    # Interior extremum of the upper quadratic, if it lies in (0.2, 1).
    with np.errstate(divide="ignore", invalid="ignore"):
        i_star = np.where(hi2 != 0, -hi1 / (2 * hi2), np.nan)
    inside = (i_star > I_BRANCH) & (i_star < I_MAX)
    f_star = np.where(inside, (hi2 * np.where(inside, i_star, 0) + hi1) * np.where(inside, i_star, 0) + hi0,
                      lo0)
    cands.append(f_star)
    # Just above the branch point the upper branch starts (small jump in c and f0).
    cands.append((hi2 * I_BRANCH + hi1) * I_BRANCH + hi0)
    stack = np.stack(np.broadcast_arrays(*cands))
    return stack.min(axis=0), stack.max(axis=0)


def inverse_current(desired_force, x, v):
    """The current (A) that makes the damper give ``desired_force`` (N) at (x (m), v (m/s)).

    Lower branch (0 <= I <= 0.2): the force is linear in I, solved in closed
    form.  Upper branch (0.2 < I <= 1): quadratic in I, the root inside
    (0.2, 1].  When both branches offer a solution the lower one is taken (it is
    the smaller current).  A force outside what the damper can give at (x, v)
    saturates to the nearer end, 0 or 1 A, whichever gives the force closer to
    the request.  The result is always finite and within [0, 1]; non-finite
    inputs raise ``ParameterError`` (a ``ValueError``).
    """
    f_d = np.asarray(desired_force, dtype=float)
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    _check_finite("desired_force", f_d, "N")
    _check_finite("x", x, "m")
    _check_finite("v", v, "m/s")
    f_d, x, v = np.broadcast_arrays(f_d, x, v)
    with np.errstate(all="ignore"):  # absurd inputs (|x| ~ 1e300 m) overflow; handled below
        return _inverse(f_d, x, v)


def _inverse(f_d, x, v):
    x_mm, v_mm = x * M_TO_MM, v * M_TO_MM
    (lo1, lo0), (hi2, hi1, hi0) = _branch_terms(x_mm, v_mm)

    # Lower branch: lo1 I + lo0 = f_d.
    i_lo = np.where(lo1 != 0, (f_d - lo0) / lo1, np.nan)
    ok_lo = np.isfinite(i_lo) & (i_lo >= I_MIN) & (i_lo <= I_BRANCH)
    # Upper branch: hi2 I^2 + hi1 I + (hi0 - f_d) = 0.  Use the numerically
    # stable form of the quadratic formula for both roots.
    c0 = hi0 - f_d
    disc = hi1 * hi1 - 4 * hi2 * c0
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    qq = -0.5 * (hi1 + np.copysign(sq, hi1))
    r1 = np.where(hi2 != 0, qq / hi2, np.nan)
    r2 = np.where(qq != 0, c0 / qq, np.nan)
    # Degenerate (hi2 == 0): linear.
    r_lin = np.where((hi2 == 0) & (hi1 != 0), -c0 / hi1, np.nan)
    roots = np.stack([r1, r2, r_lin])
    valid = np.isfinite(roots) & (roots > I_BRANCH) & (roots <= I_MAX)
    roots_v = np.where(valid, roots, np.inf)
    best_hi = roots_v.min(axis=0)
    ok_hi = np.isfinite(best_hi)

    # Unreachable request: the force is monotonic in I for a given sign of the
    # tanh term, so its extremes are at 0 and 1 A; saturate to whichever end
    # gives the nearer force.  (The branch point is a candidate too, for a
    # request that falls in the few-newton jump between the two branches.)
    cand_i = np.array([I_MIN, I_BRANCH, I_MAX])
    cand_f = np.stack([lo0, lo1 * I_BRANCH + lo0, hi2 + hi1 + hi0])
    gap = np.abs(cand_f - f_d[None])
    gap = np.where(np.isnan(gap), np.inf, gap)
    sat = cand_i[np.argmin(gap, axis=0)]

    out = np.where(ok_lo, i_lo, np.where(ok_hi, best_hi, sat))
    out = np.clip(out, I_MIN, I_MAX)  # only removes round-off at the ends
    return out.item() if out.ndim == 0 else out


def dissipated_energy(x, v, current, t):
    """Energy (J) the damper dissipates along a recorded stroke: integral of f * v dt."""
    f = force(x, v, current)
    return float(np.trapezoid(np.asarray(f) * np.asarray(v), np.asarray(t)))


def is_invertible(x, v, n_grid: int = 1001) -> np.ndarray:
    """Whether the force at (x (m), v (m/s)) is strictly monotonic in the current over [0, 1] A.

    Checked on a grid of ``n_grid`` currents, plus the jump at the branch point.
    Where it is not (very small strokes and velocities, where the tanh and the
    offset f0 pull in opposite directions), two currents give the same force
    and no inverse can recover the input.
    """
    x = np.asarray(x, dtype=float)[..., None]
    v = np.asarray(v, dtype=float)[..., None]
    grid = np.linspace(I_MIN, I_MAX, n_grid)
    grid = np.union1d(grid, [I_BRANCH, np.nextafter(I_BRANCH, 1.0)])
    f = force(x, v, grid)
    df = np.diff(f, axis=-1)
    return np.all(df > 0, axis=-1) | np.all(df < 0, axis=-1)


def force_scalar(x: float, v: float, current: float) -> float:
    """``force`` for one damper, no checks: the co-simulation's per-tick path.

    The loop has already checked the current (``cosim``) and the plant's state
    is finite (the plants check it), so this skips ``force``'s validation and
    numpy's per-call overhead (~1 µs here against ~30 µs for four dampers).
    Same formula, same units (m, m/s, A -> N).
    """
    x_mm, v_mm = x * M_TO_MM, v * M_TO_MM
    if current <= I_BRANCH:
        t = math.tanh(LOWER_BRANCH["a1"] * v_mm + LOWER_BRANCH["a2"] * x_mm)
        return ((LOWER_BRANCH["fy"][0] * t + LOWER_BRANCH["c"][0] * v_mm + LOWER_BRANCH["f0"][0]) * current
                + LOWER_BRANCH["fy"][1] * t + LOWER_BRANCH["c"][1] * v_mm + LOWER_BRANCH["k"] * x_mm
                + LOWER_BRANCH["f0"][1])
    t = math.tanh(UPPER_BRANCH["a1"] * v_mm + UPPER_BRANCH["a2"] * x_mm)
    q2 = UPPER_BRANCH["fy"][0] * t + UPPER_BRANCH["c"][0] * v_mm + UPPER_BRANCH["f0"][0]
    q1 = UPPER_BRANCH["fy"][1] * t + UPPER_BRANCH["c"][1] * v_mm + UPPER_BRANCH["f0"][1]
    q0 = UPPER_BRANCH["fy"][2] * t + UPPER_BRANCH["c"][2] * v_mm + UPPER_BRANCH["k"] * x_mm + UPPER_BRANCH["f0"][2]
    return (q2 * current + q1) * current + q0


def inverse_current_scalar(desired_force: float, x: float, v: float) -> float:
    """``inverse_current`` for one damper in plain Python floats: the per-tick path.

    Same branches, same root choice and same saturation as the vectorized
    function (the tests hold the two equal); no input checks, so the caller
    passes finite numbers (the plants guarantee a finite state).
    """
    x_mm, v_mm = x * M_TO_MM, v * M_TO_MM
    t_lo = math.tanh(LOWER_BRANCH["a1"] * v_mm + LOWER_BRANCH["a2"] * x_mm)
    lo1 = LOWER_BRANCH["fy"][0] * t_lo + LOWER_BRANCH["c"][0] * v_mm + LOWER_BRANCH["f0"][0]
    lo0 = LOWER_BRANCH["fy"][1] * t_lo + LOWER_BRANCH["c"][1] * v_mm + LOWER_BRANCH["k"] * x_mm + LOWER_BRANCH["f0"][1]
    if lo1 != 0.0:
        i_lo = (desired_force - lo0) / lo1
        if I_MIN <= i_lo <= I_BRANCH:
            return i_lo
    t_hi = math.tanh(UPPER_BRANCH["a1"] * v_mm + UPPER_BRANCH["a2"] * x_mm)
    hi2 = UPPER_BRANCH["fy"][0] * t_hi + UPPER_BRANCH["c"][0] * v_mm + UPPER_BRANCH["f0"][0]
    hi1 = UPPER_BRANCH["fy"][1] * t_hi + UPPER_BRANCH["c"][1] * v_mm + UPPER_BRANCH["f0"][1]
    hi0 = UPPER_BRANCH["fy"][2] * t_hi + UPPER_BRANCH["c"][2] * v_mm + UPPER_BRANCH["k"] * x_mm + UPPER_BRANCH["f0"][2]
    c0 = hi0 - desired_force
    best = math.inf
    if hi2 == 0.0:
        if hi1 != 0.0:
            best = -c0 / hi1
            best = best if I_BRANCH < best <= I_MAX else math.inf
    else:
        disc = hi1 * hi1 - 4.0 * hi2 * c0
        if disc >= 0.0:
            qq = -0.5 * (hi1 + math.copysign(math.sqrt(disc), hi1))
            for r in (qq / hi2, c0 / qq if qq != 0.0 else math.inf):
                if I_BRANCH < r <= I_MAX and r < best:
                    best = r
    if best < math.inf:
        return best
    # Unreachable: the end (or the branch point) whose force is nearest.
    cands = ((I_MIN, lo0), (I_BRANCH, lo1 * I_BRANCH + lo0), (I_MAX, hi2 + hi1 + hi0))
    return min(cands, key=lambda c: abs(c[1] - desired_force))[0]
