"""The Gymnasium environment's per-tick monitor, compiled: the reward's terms and the contact-loss watch.

A monitor part (:mod:`hoist_kernels.tick`) of the one signature::

    monitor(record, params, state, out) -> 0 go on, 1 a contact loss ends the episode at this tick

The same operations in the same order as ``hoist_mj.envs.reward.Reward.step``
and the contact count of ``SemiActiveEnv.step`` (the Python references; the
tests hold the two to each other).

Parameters (:func:`params`): ``[first, n_window, squared (0/1), score (0/1), rms factor, peak factor,
squared factor, energy penalty, T (s), chatter factor, lost force (N), off limit (ticks)]``.
State: ``[sum of a^2, peak |a|, score, has previous (0/1), previous commands (4), ticks off (4), any off]``.
Out: ``[reward, shoe (1-4, 0 none: the last shoe whose loss outlasted the limit), score, acceleration (m/s^2)]``
(all a step returns, read at once).
"""

from __future__ import annotations

import math

import numpy as np

from hoist_kernels.parts import stage_kernel
from hoist_kernels.tick import REC_ACC, REC_COMMAND, REC_FORCE, REC_K, REC_RATE, REC_ROLLER

P_FIRST, P_N_WINDOW, P_SQUARED, P_SCORE, P_RMS, P_PEAK, P_SQ, P_ENERGY, P_DT, P_CHATTER, P_LOST, P_OFF_LIMIT = range(12)
P_SIZE = 12
S_SUM_SQ, S_PEAK, S_SCORE, S_HAS_PREV, S_PREV, S_OFF, S_ANY_OFF = 0, 1, 2, 3, 4, 8, 12
STATE_SIZE = 13
O_REWARD, O_SHOE, O_SCORE, O_ACC = range(4)
OUT_SIZE = 4


def params(first: int, n_window: int, kind: str, rms: float, peak: float, squared: float, energy: float, dt: float,
           chatter: float, lost_force: float, off_limit: float) -> np.ndarray:
    """The parameter array of :func:`monitor` (the module docstring's layout)."""
    return np.array([first, n_window, kind == "squared", kind == "score", rms, peak, squared, energy, dt, chatter,
                     lost_force, off_limit], dtype=np.float64)


@stage_kernel
def monitor(record, params, state, out):
    k = record[REC_K]
    acc = record[REC_ACC]
    r = 0.0
    if params[P_SQUARED] != 0.0:
        r = -acc * acc * params[P_SQ]
    if k >= params[P_FIRST]:
        state[S_SUM_SQ] += acc * acc
        if abs(acc) > state[S_PEAK]:  # as Python's max(peak, |a|): the peak kept unless |a| exceeds it
            state[S_PEAK] = abs(acc)
        s = params[P_RMS] * math.sqrt(state[S_SUM_SQ] / params[P_N_WINDOW]) + params[P_PEAK] * state[S_PEAK]
        if params[P_SCORE] != 0.0:
            r = state[S_SCORE] - s
        state[S_SCORE] = s
    if params[P_ENERGY] != 0.0:
        e = 0.0
        for i in range(4):
            e += record[REC_FORCE + i] * record[REC_RATE + i]
        r -= params[P_ENERGY] * e * params[P_DT]
    if params[P_CHATTER] != 0.0:
        if state[S_HAS_PREV] != 0.0:
            d = 0.0
            for i in range(4):
                d += abs(record[REC_COMMAND + i] - state[S_PREV + i])
            r -= params[P_CHATTER] * d
        for i in range(4):
            state[S_PREV + i] = record[REC_COMMAND + i]
        state[S_HAS_PREV] = 1.0
    out[O_REWARD] = r
    out[O_SCORE] = state[S_SCORE]
    out[O_SHOE] = 0.0
    out[O_ACC] = acc
    lost = params[P_LOST]
    low = min(min(record[REC_ROLLER], record[REC_ROLLER + 1]), min(record[REC_ROLLER + 2], record[REC_ROLLER + 3]))
    if not (low <= lost or state[S_ANY_OFF] != 0.0):  # the common case: every roller on its guide
        return 0
    stop = 0
    any_off = 0.0
    for i in range(4):
        if record[REC_ROLLER + i] <= lost:
            state[S_OFF + i] += 1.0
        else:
            state[S_OFF + i] = 0.0
        if state[S_OFF + i] > params[P_OFF_LIMIT]:
            stop = 1
            out[O_SHOE] = i + 1.0
        if state[S_OFF + i] != 0.0:
            any_off = 1.0
    state[S_ANY_OFF] = any_off
    return stop
