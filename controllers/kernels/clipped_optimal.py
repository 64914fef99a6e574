"""Compiled clipped-optimal law (``ClippedOptimal``, Dyke et al. 1996): LQR forces, clipped to 0 or 1 A.

Per tick: desired forces ``f_c = -K [δ; V; V_r]`` (N, ``K`` the law's (4, 12)
gain on the observable state, the sums in column order), the damper force
``f_m`` at the present stroke and rate under the previous tick's current, and
``I_on`` where ``(f_c - f_m) f_m > 0``, else ``I_off``.  The products are
loops where the Python law calls BLAS: round-off apart, the same law.

Parameters: ``[I_on, I_off (A), -K row by row (48), damper coefficients]``;
state: the four previous currents (A), ``I_off`` at reset.
"""

from __future__ import annotations

import numpy as np

from hoist_kernels.parts import OBS_DEFLECTION, OBS_DEFLECTION_RATE, OBS_V, OBS_VR, law_kernel
from hoist_mj.kernels import mr_damper as damper_kernels
from hoist_mj.model import mr_damper as mr_damper_model

_GAIN, _COEFFS = 2, 50


def params(i_on: float, i_off: float, neg_gain: np.ndarray) -> np.ndarray:
    """The parameter array of :func:`clipped_optimal` (``neg_gain``: the law's ``-K``, shape (4, 12))."""
    neg_gain = np.asarray(neg_gain, dtype=np.float64)
    if neg_gain.shape != (4, 12):
        raise ValueError(f"clipped-optimal kernel: gain of shape {neg_gain.shape}: allowed (4, 12)")
    return np.concatenate([[i_on, i_off], neg_gain.ravel(), mr_damper_model.compiled_coefficients()])


@law_kernel
def clipped_optimal(obs, params, state, command):
    i_on, i_off = params[0], params[1]
    c = params[_COEFFS:]
    for i in range(4):
        row = _GAIN + 12 * i
        fc = 0.0
        for j in range(4):
            fc += params[row + j] * obs[OBS_DEFLECTION + j]
        for j in range(4):
            fc += params[row + 4 + j] * obs[OBS_V + j]
        for j in range(4):
            fc += params[row + 8 + j] * obs[OBS_VR + j]
        fm = damper_kernels.force(obs[OBS_DEFLECTION + i], obs[OBS_DEFLECTION_RATE + i], state[i], c)
        command[i] = i_on if (fc - fm) * fm > 0.0 else i_off
    for i in range(4):
        state[i] = command[i]
    return 0
