"""Compiled PID on the container acceleration through the inverse damper model (``PIDSemiActive``).

The equations of ``controllers.pid`` at control period ``T`` (s), error
``e_k = a_k`` (m/s^2), integral clamp ``|K_i z| <= integral_limit`` (N):

* derivative ``d_k``: the raw backward difference ``(e_k - e_(k-1)) / T``
  (zero on the first tick), or Simulink's filtered derivative ``N s / (s + N)``
  with filter state ``f`` (starts at 0): backward Euler
  ``f_k = (f_(k-1) + N T e_k) / (1 + N T)``, ``d_k = N (e_k - f_k)``; ZOH or
  forward Euler ``d_k = N (e_k - f_k)``, then ``f_(k+1) = p f_k + (1 - p) e_k``
  with the discrete pole ``p`` (``exp(-N T)`` or ``1 - N T``);
* integral: backward Euler ``z_k = clamp(z_(k-1) + T e_k)`` used at once; the
  other discretisations use ``z_k`` and then advance ``z_(k+1) = clamp(z_k + T e_k)``;
* ``u = -(K_p e_k + K_i z + K_d d_k)`` (N), damper ``i`` asked for ``s_i u``
  (side signs ``s``) and given ``inverse_current(s_i u, delta_i, ddelta_i/dt)``.

Parameters (:func:`params`)::

    [kp, ki, kd, T, integral_limit, filtered (0/1), N (1/s), pole, backward (0/1),
     side signs (4), damper coefficients (hoist_mj.model.mr_damper.compiled_coefficients())]

State: ``[z, f, e_(k-1), have e_(k-1) (0/1)]``, zeros at reset.
"""

from __future__ import annotations

import numpy as np

from hoist_kernels.parts import OBS_ACC, OBS_DEFLECTION, OBS_DEFLECTION_RATE, law_kernel
from hoist_mj.kernels import mr_damper as damper_kernels
from hoist_mj.model import mr_damper as mr_damper_model

KP, KI, KD, PERIOD, LIMIT, FILTERED, N_FILTER, POLE, BACKWARD = range(9)
SIDE = 9
COEFFS = 13
STATE_SIZE = 4


def params(kp: float, ki: float, kd: float, control_period: float, integral_limit: float,
           filter_coefficient: float | None, pole: float | None, backward: bool, side_sign) -> np.ndarray:
    """The parameter array of :func:`pid` (layout in the module docstring).

    ``filter_coefficient=None``: the raw difference.
    """
    filtered = filter_coefficient is not None
    head = [kp, ki, kd, control_period, integral_limit, 1.0 if filtered else 0.0,
            filter_coefficient if filtered else 0.0, pole if filtered and pole is not None else 0.0,
            1.0 if backward else 0.0]
    side = np.asarray(side_sign, dtype=np.float64)
    if side.shape != (4,):
        raise ValueError(f"pid kernel: side_sign has shape {side.shape}: allowed (4,)")
    return np.concatenate([np.array(head, dtype=np.float64), side, mr_damper_model.compiled_coefficients()])


@law_kernel
def pid(obs, params, state, command):
    e = obs[OBS_ACC]
    T, ki = params[PERIOD], params[KI]
    backward = params[BACKWARD] != 0.0
    z_max = params[LIMIT] / ki if ki > 0 else 0.0
    if backward:  # the present sample enters the integral before the output
        z = state[0] + e * T
        if ki > 0:
            z = max(z, -z_max)
            z = min(z, z_max)
        state[0] = z
    z = state[0]
    if params[FILTERED] == 0.0:
        de = 0.0 if state[3] == 0.0 else (e - state[2]) / T
    elif backward:
        n = params[N_FILTER]
        state[1] = (state[1] + n * T * e) / (1.0 + n * T)
        de = n * (e - state[1])
    else:  # zoh / forward Euler: output from the states at t_k, then advance them over the hold
        n, pole = params[N_FILTER], params[POLE]
        de = n * (e - state[1])
        state[1] = pole * state[1] + (1.0 - pole) * e
    if not backward:
        zn = state[0] + e * T
        if ki > 0:
            zn = max(zn, -z_max)
            zn = min(zn, z_max)
        state[0] = zn
    state[2] = e
    state[3] = 1.0
    u = -(params[KP] * e + ki * z + params[KD] * de)
    c = params[COEFFS:]
    for i in range(4):
        command[i] = damper_kernels.inverse_current(params[SIDE + i] * u, obs[OBS_DEFLECTION + i],
                                                    obs[OBS_DEFLECTION_RATE + i], c)
    return 0
