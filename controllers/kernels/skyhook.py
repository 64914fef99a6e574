"""Compiled on-off skyhook: ``params = [I_on, I_off]`` (A); I_on where ``V V_r > 0``, else I_off (``Skyhook``)."""

from __future__ import annotations

from hoist_kernels.parts import OBS_V, OBS_VR, law_kernel


@law_kernel
def skyhook(obs, params, state, command):
    for i in range(4):
        command[i] = params[0] if obs[OBS_V + i] * obs[OBS_VR + i] > 0.0 else params[1]
    return 0
