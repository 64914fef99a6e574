"""Compiled constant-current law (``ConstantCurrent``, ``NoDamper``): the same current on all four dampers."""

from __future__ import annotations

from hoist_kernels.parts import law_kernel


@law_kernel
def constant(obs, params, state, command):
    """``params = [current (A)]``: every damper gets it."""
    for i in range(4):
        command[i] = params[0]
    return 0
