"""Compiled damper lag (``hoist_mj.model.damper_dynamics.DamperLag``): the effective currents behind the commands.

A stage of the one signature (:mod:`hoist_kernels.parts`)::

    lag(command, params, state, current) -> 0

``params = [a_up, b_up, a_down, b_down]``: per direction the state factor
``a = exp(-T/tau)`` and the mean factor ``b = (tau/T)(1 - a)`` (both 0 for
``tau = 0``); ``state``: the four effective currents (A), 0 at reset.  Per
damper, as ``DamperLag.step`` in the same order: the direction is up where the
command exceeds the effective current, ``gap = I_e - I_c``, the period's mean
``I_c + gap b`` is written to ``current`` and the state becomes ``I_c + gap a``.
"""

from __future__ import annotations

import numpy as np

from hoist_kernels.parts import stage_kernel

A_UP, B_UP, A_DOWN, B_DOWN = range(4)
STATE_SIZE = 4


def params(up: tuple[float, float], down: tuple[float, float]) -> np.ndarray:
    """The parameter array of :func:`lag` from the (state, mean) factors of each direction."""
    return np.array([up[0], up[1], down[0], down[1]], dtype=np.float64)


@stage_kernel
def lag(command, params, state, current):
    for i in range(4):
        c = command[i]
        y = state[i]
        if c > y:
            a, b = params[A_UP], params[B_UP]
        else:
            a, b = params[A_DOWN], params[B_DOWN]
        gap = y - c
        current[i] = c + gap * b
        state[i] = c + gap * a
    return 0
