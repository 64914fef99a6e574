"""The MR damper's tanh model and its inverse as compiled scalar kernels (same arithmetic as the Python ones).

:func:`force` is :func:`hoist_mj.model.mr_damper.force_scalar` and
:func:`inverse_current` is :func:`hoist_mj.model.mr_damper.inverse_current_scalar`,
operation for operation in the same order (numba keeps Python's evaluation
order without fastmath, and ``math.tanh`` is the C library's in both), so they
agree to the last bit.  Units: stroke m, stroke rate m/s, current A, force N.

The identified coefficients (Table 3 of the source paper, in
:mod:`hoist_mj.model.mr_damper`) reach the kernels as an array built at run
time from that module (``mr_damper.compiled_coefficients()``, packed by
:func:`coefficients`): editing the model there changes the compiled path too,
with no stale constant in a cache.  The kernel layer imports nothing of the
model: the model hands its numbers down.
"""

from __future__ import annotations

import math

import numpy as np
from numba import types

from hoist_kernels.cache import kernel_jit

# Positions in the coefficient array.
LO_FY1, LO_FY0, LO_A1, LO_A2, LO_C1, LO_C0, LO_K, LO_F01, LO_F00 = range(9)
HI_FY2, HI_FY1, HI_FY0, HI_A1, HI_A2, HI_C2, HI_C1, HI_C0, HI_K, HI_F02, HI_F01, HI_F00 = range(9, 21)
I_MIN, I_BRANCH, I_MAX, M_TO_MM = range(21, 25)
N_COEFFICIENTS = 25


def coefficients(lo: dict, hi: dict, i_min: float, i_branch: float, i_max: float, m_to_mm: float) -> np.ndarray:
    """The two branches ``lo``, ``hi`` (as ``hoist_mj.model.mr_damper.LOWER_BRANCH``, ``UPPER_BRANCH``), the
    current limits (A) and the stroke scale, in the kernels' order (float64, ``N_COEFFICIENTS``)."""
    out = np.array([lo["fy"][0], lo["fy"][1], lo["a1"], lo["a2"], lo["c"][0], lo["c"][1], lo["k"], lo["f0"][0],
                    lo["f0"][1],
                    hi["fy"][0], hi["fy"][1], hi["fy"][2], hi["a1"], hi["a2"], hi["c"][0], hi["c"][1], hi["c"][2],
                    hi["k"], hi["f0"][0], hi["f0"][1], hi["f0"][2],
                    i_min, i_branch, i_max, m_to_mm], dtype=np.float64)
    assert out.shape == (N_COEFFICIENTS,)
    return out


_C = types.float64[::1]


@kernel_jit(types.float64(types.float64, types.float64, types.float64, _C))
def force(x, v, current, c):
    """Damper force (N) at stroke ``x`` (m), rate ``v`` (m/s), ``current`` (A); no checks (the loop checks)."""
    x_mm, v_mm = x * c[M_TO_MM], v * c[M_TO_MM]
    if current <= c[I_BRANCH]:
        t = math.tanh(c[LO_A1] * v_mm + c[LO_A2] * x_mm)
        return ((c[LO_FY1] * t + c[LO_C1] * v_mm + c[LO_F01]) * current
                + c[LO_FY0] * t + c[LO_C0] * v_mm + c[LO_K] * x_mm + c[LO_F00])
    t = math.tanh(c[HI_A1] * v_mm + c[HI_A2] * x_mm)
    q2 = c[HI_FY2] * t + c[HI_C2] * v_mm + c[HI_F02]
    q1 = c[HI_FY1] * t + c[HI_C1] * v_mm + c[HI_F01]
    q0 = c[HI_FY0] * t + c[HI_C0] * v_mm + c[HI_K] * x_mm + c[HI_F00]
    return (q2 * current + q1) * current + q0


@kernel_jit(types.float64(types.float64, types.float64, types.float64, _C))
def inverse_current(desired_force, x, v, c):
    """The current (A, in [0, 1]) giving ``desired_force`` (N) at (``x`` m, ``v`` m/s).

    As ``mr_damper.inverse_current_scalar``, branch for branch.
    """
    i_min, i_branch, i_max = c[I_MIN], c[I_BRANCH], c[I_MAX]
    x_mm, v_mm = x * c[M_TO_MM], v * c[M_TO_MM]
    t_lo = math.tanh(c[LO_A1] * v_mm + c[LO_A2] * x_mm)
    lo1 = c[LO_FY1] * t_lo + c[LO_C1] * v_mm + c[LO_F01]
    lo0 = c[LO_FY0] * t_lo + c[LO_C0] * v_mm + c[LO_K] * x_mm + c[LO_F00]
    if lo1 != 0.0:
        i_lo = (desired_force - lo0) / lo1
        if i_min <= i_lo <= i_branch:
            return i_lo
    t_hi = math.tanh(c[HI_A1] * v_mm + c[HI_A2] * x_mm)
    hi2 = c[HI_FY2] * t_hi + c[HI_C2] * v_mm + c[HI_F02]
    hi1 = c[HI_FY1] * t_hi + c[HI_C1] * v_mm + c[HI_F01]
    hi0 = c[HI_FY0] * t_hi + c[HI_C0] * v_mm + c[HI_K] * x_mm + c[HI_F00]
    c0 = hi0 - desired_force
    best = math.inf
    if hi2 == 0.0:
        if hi1 != 0.0:
            best = -c0 / hi1
            best = best if i_branch < best <= i_max else math.inf
    else:
        disc = hi1 * hi1 - 4.0 * hi2 * c0
        if disc >= 0.0:
            qq = -0.5 * (hi1 + math.copysign(math.sqrt(disc), hi1))
            r = qq / hi2
            if i_branch < r <= i_max and r < best:
                best = r
            r = c0 / qq if qq != 0.0 else math.inf
            if i_branch < r <= i_max and r < best:
                best = r
    if best < math.inf:
        return best
    # Unreachable: the end (or the branch point) whose force is nearest; the first of equals wins, as min() does.
    out, gap = i_min, abs(lo0 - desired_force)
    g = abs(lo1 * i_branch + lo0 - desired_force)
    if g < gap:
        out, gap = i_branch, g
    if abs(hi2 + hi1 + hi0 - desired_force) < gap:
        out = i_max
    return out
