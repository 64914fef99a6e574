"""Compiled actuators: MR dampers, no damper, an ideal force actuator (``hoist_mj.sim.actuation``).

Each actuator is two parts of the one signature (:mod:`hoist_kernels.parts`)::

    check(obs, command, params, force) -> int64     1 where the Python ``check`` refuses the commands, else 0
    force(obs, current, params, force) -> int64     the four forces (N) at the strokes and rates in ``obs``

so that a damper lag can sit between them (the check reads the commands, the
forces follow the effective currents).  An actuation object offers them
through ``kernel()``, returning a :class:`hoist_kernels.parts.ActuatorKernel`.
"""

from __future__ import annotations

from hoist_kernels.parts import OBS_DEFLECTION, OBS_DEFLECTION_RATE, actuator_kernel
from hoist_mj.kernels import mr_damper as damper


@actuator_kernel
def mr_dampers_check(obs, command, params, force):
    """``params``: the damper model's coefficients (``hoist_mj.kernels.mr_damper.coefficients``)."""
    lo, hi = params[damper.I_MIN], params[damper.I_MAX]
    for i in range(4):
        if not (command[i] >= lo and command[i] <= hi):  # False for NaN too
            return 1
    return 0


@actuator_kernel
def mr_dampers_force(obs, current, params, force):
    """The tanh model at each damper's stroke, rate and current (no checks: the current was checked)."""
    for i in range(4):
        force[i] = damper.force(obs[OBS_DEFLECTION + i], obs[OBS_DEFLECTION_RATE + i], current[i], params)
    return 0


@actuator_kernel
def accept_any(obs, command, params, force):
    """No damper fitted: any four numbers are accepted (and ignored)."""
    return 0


@actuator_kernel
def no_force(obs, current, params, force):
    """No damper fitted: no force."""
    for i in range(4):
        force[i] = 0.0
    return 0


@actuator_kernel
def ideal_force_check(obs, command, params, force):
    """``params = [max_force (N)]``: refused beyond ±max_force or NaN."""
    for i in range(4):
        if not (abs(command[i]) <= params[0]):
            return 1
    return 0


@actuator_kernel
def ideal_force(obs, command, params, force):
    """The command is the force."""
    for i in range(4):
        force[i] = command[i]
    return 0
