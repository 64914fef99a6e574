"""Compiled skyhook-groundhook blend through the inverse damper model (``HybridSkyGround``).

Per damper: ``sky = V`` where ``V V_r > 0`` (else 0), ``gnd = -(V - V_r)`` where
``-(V - V_r) V_r > 0`` (else 0), demand ``G (alpha sky + (1 - alpha) gnd)`` (N);
where it is not zero the damper is asked for ``-s_i`` times it through the
inverse model, else it gets ``I_off``.  Same operations, same order as the
Python law.

Parameters: ``[alpha, G (N s/m), I_off (A), -s_1 .. -s_4, damper coefficients]``.
"""

from __future__ import annotations

import numpy as np

from hoist_kernels.parts import OBS_DEFLECTION, OBS_DEFLECTION_RATE, OBS_V, OBS_VR, law_kernel
from hoist_mj.kernels import mr_damper as damper_kernels
from hoist_mj.model import mr_damper as mr_damper_model

_NEG_SIDE, _COEFFS = 3, 7


def params(alpha: float, gain: float, i_off: float, neg_side) -> np.ndarray:
    """The parameter array of :func:`hybrid`."""
    return np.concatenate([[alpha, gain, i_off], np.asarray(neg_side, dtype=np.float64),
                           mr_damper_model.compiled_coefficients()])


@law_kernel
def hybrid(obs, params, state, command):
    a, g, i_off = params[0], params[1], params[2]
    c = params[_COEFFS:]
    for i in range(4):
        v, vr = obs[OBS_V + i], obs[OBS_VR + i]
        sky = v if v * vr > 0.0 else 0.0
        shoe_v = v - vr
        gnd = -shoe_v if -shoe_v * vr > 0.0 else 0.0
        demand = g * (a * sky + (1.0 - a) * gnd)
        if demand != 0.0:
            command[i] = damper_kernels.inverse_current(params[_NEG_SIDE + i] * demand, obs[OBS_DEFLECTION + i],
                                                        obs[OBS_DEFLECTION_RATE + i], c)
        else:
            command[i] = i_off
    return 0
