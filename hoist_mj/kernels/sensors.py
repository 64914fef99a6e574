"""Compiled sensor chain (``hoist_mj.model.sensors.Sensors``): what the controller sees, from the true observation.

A stage of the one signature (:mod:`hoist_kernels.parts`)::

    sensors(true_obs, params, state, seen_obs) -> 0

The same operations in the same order as ``Sensors.observe`` (see that module
for the model), on a noise table drawn before the run exactly as the Python
model draws it (``numpy.random.default_rng(seed)``, blocks of
``hoist_mj.model.sensors.N_CHANNELS`` standard normals per tick), so the two
agree to the last bit.

Parameters (:func:`params`)::

    [T (s), acc_bias (m/s^2), acc_noise (m/s^2), stroke_noise (m), estimated (0/1), ideal (0/1),
     alpha, g (s), beta, -s_1 .. -s_4, rows, noise (rows x N_CHANNELS, row k = tick k)]

State: ``[row, first (1/0), V_prev (4), V_hat (4), delta_prev (4), rate (4)]``,
``[0, 1, 0 ...]`` at reset.  An ideal chain copies its input.
"""

from __future__ import annotations

import numpy as np

from hoist_kernels.parts import (
    OBS_ACC,
    OBS_DEFLECTION,
    OBS_DEFLECTION_RATE,
    OBS_SIZE,
    OBS_T,
    OBS_V,
    OBS_VR,
    stage_kernel,
)

#: Standard normals per tick: CoM accelerometer, 4 shoe accelerometers, 4 stroke sensors (n[0], n[1 + i],
#: n[5 + i] below).  The Python model draws as many (``hoist_mj.model.sensors.N_CHANNELS``); the kernel layer
#: imports nothing of the model, and the two engines' bit-for-bit tests fail if the counts part.
N_CHANNELS = 9
PERIOD, BIAS, ACC_NOISE, STROKE_NOISE, ESTIMATED, IDEAL, ALPHA, GAIN, BETA = range(9)
NEG_SIDE = 9
ROWS = 13
NOISE = 14
S_ROW, S_FIRST, S_V_PREV, S_V_HAT, S_D_PREV, S_RATE = 0, 1, 2, 6, 10, 14
STATE_SIZE = 18


def params(period: float, acc_bias: float, acc_noise: float, stroke_noise: float, estimated: bool, ideal: bool,
           alpha: float, gain: float, beta: float, neg_side, noise: np.ndarray) -> np.ndarray:
    """The parameter array of :func:`sensors` (layout in the module docstring); ``noise``: (rows, N_CHANNELS)."""
    noise = np.asarray(noise, dtype=np.float64)
    if noise.ndim != 2 or noise.shape[1] != N_CHANNELS:
        raise ValueError(f"sensor kernel: noise of shape {noise.shape}: allowed (rows, {N_CHANNELS})")
    head = [period, acc_bias, acc_noise, stroke_noise, float(bool(estimated)), float(bool(ideal)), alpha, gain, beta]
    side = np.asarray(neg_side, dtype=np.float64)
    if side.shape != (4,):
        raise ValueError(f"sensor kernel: neg_side of shape {side.shape}: allowed (4,)")
    return np.concatenate([np.array(head), side, [float(noise.shape[0])], noise.ravel()])


def reset_state() -> np.ndarray:
    """The state at reset: row 0, first tick."""
    state = np.zeros(STATE_SIZE)
    state[S_FIRST] = 1.0
    return state


@stage_kernel
def sensors(true_obs, params, state, seen):
    if params[IDEAL] != 0.0:
        for j in range(OBS_SIZE):
            seen[j] = true_obs[j]
        return 0
    row = int(state[S_ROW])
    if row >= int(params[ROWS]):  # more ticks than the table was drawn for: a caller's error, not a silent repeat
        for j in range(OBS_SIZE):
            seen[j] = np.nan
        return 0
    state[S_ROW] = row + 1.0
    n = params[NOISE + N_CHANNELS * row:NOISE + N_CHANNELS * (row + 1)]
    bias, sa = params[BIAS], params[ACC_NOISE]
    seen[OBS_T] = true_obs[OBS_T]
    seen[OBS_ACC] = true_obs[OBS_ACC] + bias + sa * n[0]
    sd = params[STROKE_NOISE]
    for i in range(4):
        d = true_obs[OBS_DEFLECTION + i]
        seen[OBS_DEFLECTION + i] = d + sd * n[5 + i] if sd != 0.0 else d
    first = state[S_FIRST] != 0.0
    state[S_FIRST] = 0.0
    if params[ESTIMATED] == 0.0:
        for i in range(4):
            seen[OBS_V + i] = true_obs[OBS_V + i]
            seen[OBS_VR + i] = true_obs[OBS_VR + i]
            seen[OBS_DEFLECTION_RATE + i] = true_obs[OBS_DEFLECTION_RATE + i]
        return 0
    if not first:
        T, alpha, g, beta = params[PERIOD], params[ALPHA], params[GAIN], params[BETA]
        for i in range(4):
            v = true_obs[OBS_V + i]
            d = seen[OBS_DEFLECTION + i]
            state[S_V_HAT + i] = alpha * state[S_V_HAT + i] + g * ((v - state[S_V_PREV + i]) / T + bias + sa * n[1 + i])
            state[S_RATE + i] = beta * state[S_RATE + i] + (1.0 - beta) * ((d - state[S_D_PREV + i]) / T)
    for i in range(4):
        state[S_V_PREV + i] = true_obs[OBS_V + i]
        state[S_D_PREV + i] = seen[OBS_DEFLECTION + i]
        rate = state[S_RATE + i]
        seen[OBS_V + i] = state[S_V_HAT + i]
        seen[OBS_VR + i] = params[NEG_SIDE + i] * rate
        seen[OBS_DEFLECTION_RATE + i] = rate
    return 0
