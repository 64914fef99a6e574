"""One control tick from the plant's observation to the four forces, the same compiled function on every plant.

A plant's compiled loop writes the true observation into the chain's buffer
and calls :func:`step`, which runs the parts of the run (their
``kernel()`` descriptions, :mod:`hoist_kernels.parts`) in the order the
Python engine (``hoist_mj.sim.loop.run``) calls their Python objects:

1. the sensor chain (if any): what the controller sees, from the true observation;
2. the law: four commands from what it sees;
3. the actuator's ``check`` of the commands (refused: :data:`REFUSED`, commands left in the buffer);
4. the damper lag (if any): the effective currents from the commands;
5. the actuator's ``force``: the four forces at the true strokes and rates.

:class:`Chain` holds the parts and packs them (:meth:`Chain.pack`) into the two
arrays :func:`step` takes: ``iw`` (int64: the parts' addresses, 0 for an absent
stage, and the offsets of their parameters and states in ``w``) and ``w``
(float64: the buffers at the ``W_*`` offsets, then each part's parameters and
state).  A plant's loop reads the commands at ``W_COMMAND`` and the forces at
``W_FORCE`` after the call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import types

from hoist_kernels.cache import kernel_jit
from hoist_kernels.parts import OBS_SIZE, ActuatorKernel, LawKernel, StageKernel, call_kernel

# iw: addresses, then offsets into w
C_LAW, C_CHECK, C_FORCE, C_SENSORS, C_LAG = range(5)
C_LAW_PARAMS, C_LAW_STATE, C_ACT_PARAMS, C_SENSORS_PARAMS, C_SENSORS_STATE, C_LAG_PARAMS, C_LAG_STATE, C_END = range(
    5, 13)
IW_SIZE = 13
# w: buffers
W_TRUE = 0  #: the plant's observation (OBS_SIZE)
W_SEEN = W_TRUE + OBS_SIZE  #: what the law sees: the sensor chain's output (OBS_SIZE)
W_COMMAND = W_SEEN + OBS_SIZE  #: the law's four commands
W_CURRENT = W_COMMAND + 4  #: the four effective currents after the damper lag
W_FORCE = W_CURRENT + 4  #: the four forces
W_HEAD = W_FORCE + 4
#: Status of :func:`step`.
OK, REFUSED = 0, 1


@dataclass
class Chain:
    """The compiled parts of one run: the law, the actuator, and the optional sensor chain and damper lag."""

    law: LawKernel | None
    actuator: ActuatorKernel
    sensors: StageKernel | None = None
    lag: StageKernel | None = None

    @property
    def reads_acc(self) -> bool:
        """Whether the law reads the acceleration (so the plant must provide it); without a law (the commands
        come from outside the loop, :func:`sense` and :func:`actuate` called apart) whoever sees the
        observation may read it: True."""
        return True if self.law is None else bool(self.law.reads_acc)

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """``(iw, w)`` for :func:`step`, the parts' parameters and states copied (the descriptions stay as given)."""
        iw = np.zeros(IW_SIZE, dtype=np.int64)
        law = self.law
        iw[C_LAW] = 0 if law is None else law.address
        iw[C_CHECK], iw[C_FORCE] = self.actuator.check_address, self.actuator.force_address
        iw[C_SENSORS] = 0 if self.sensors is None else self.sensors.address
        iw[C_LAG] = 0 if self.lag is None else self.lag.address
        empty = np.zeros(0)
        sensors, lag = self.sensors, self.lag
        parts = ((C_LAW_PARAMS, empty if law is None else law.params),
                 (C_LAW_STATE, empty if law is None else law.state),
                 (C_ACT_PARAMS, self.actuator.params),
                 (C_SENSORS_PARAMS, empty if sensors is None else sensors.params),
                 (C_SENSORS_STATE, empty if sensors is None else sensors.state),
                 (C_LAG_PARAMS, empty if lag is None else lag.params),
                 (C_LAG_STATE, empty if lag is None else lag.state))
        offset = W_HEAD
        for slot, part in parts:
            iw[slot] = offset
            offset += len(part)
        iw[C_END] = offset
        w = np.zeros(offset)
        w[W_HEAD:] = np.concatenate([part for _, part in parts])
        return iw, w


@kernel_jit(types.int64(types.int64[::1], types.float64[::1]))
def sense(iw, w):
    """Stage 1, the sensor chain (if any) on the observation at ``w[W_TRUE:]``: what the law sees, at
    :data:`W_SEEN` (or the true observation itself when there is no sensor chain: the offset returned)."""
    if iw[C_SENSORS] == 0:
        return W_TRUE
    call_kernel(iw[C_SENSORS], w[W_TRUE:W_TRUE + OBS_SIZE], w[iw[C_SENSORS_PARAMS]:iw[C_SENSORS_STATE]],
                w[iw[C_SENSORS_STATE]:iw[C_LAG_PARAMS]], w[W_SEEN:W_SEEN + OBS_SIZE])
    return W_SEEN


@kernel_jit(types.int64(types.int64[::1], types.float64[::1]))
def actuate(iw, w):
    """Stages 3 to 5 on the commands at :data:`W_COMMAND`: the actuator's check (:data:`REFUSED`: nothing
    else done, no state changed), the damper lag (if any) and the forces at :data:`W_FORCE`; :data:`OK`."""
    true_obs = w[W_TRUE:W_TRUE + OBS_SIZE]
    command = w[W_COMMAND:W_COMMAND + 4]
    act_params = w[iw[C_ACT_PARAMS]:iw[C_SENSORS_PARAMS]]
    force = w[W_FORCE:W_FORCE + 4]
    if call_kernel(iw[C_CHECK], true_obs, command, act_params, force) != 0:
        return REFUSED
    current = command
    if iw[C_LAG] != 0:
        current = w[W_CURRENT:W_CURRENT + 4]
        call_kernel(iw[C_LAG], command, w[iw[C_LAG_PARAMS]:iw[C_LAG_STATE]], w[iw[C_LAG_STATE]:iw[C_END]], current)
    call_kernel(iw[C_FORCE], true_obs, current, act_params, force)
    return OK


@kernel_jit(types.int64(types.int64[::1], types.float64[::1]))
def step(iw, w):
    """One tick of the chain on the observation at ``w[W_TRUE:]``: :data:`OK` or :data:`REFUSED`.

    :func:`sense`, the law on what it sees, then :func:`actuate`; a loop whose commands come from
    outside (the Gymnasium environment's actions) calls the two halves itself.
    """
    seen = sense(iw, w)
    call_kernel(iw[C_LAW], w[seen:seen + OBS_SIZE], w[iw[C_LAW_PARAMS]:iw[C_LAW_STATE]],
                w[iw[C_LAW_STATE]:iw[C_ACT_PARAMS]], w[W_COMMAND:W_COMMAND + 4])
    return actuate(iw, w)
