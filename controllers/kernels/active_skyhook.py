"""Compiled active skyhook for ideal force actuators: ``f_i = clip(g_i V_i, ±limit)`` (N), ``g_i = -s_i c_sky``.

Parameters: ``[g_1 .. g_4 (N s/m), limit (N)]``.
"""

from __future__ import annotations

from hoist_kernels.parts import OBS_V, law_kernel


@law_kernel
def active_skyhook(obs, params, state, command):
    lim = params[4]
    for i in range(4):
        f = params[i] * obs[OBS_V + i]
        command[i] = min(max(f, -lim), lim)  # numpy's clip: min(max(x, lo), hi)
    return 0
