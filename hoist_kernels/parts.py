"""The parts of a compiled run, the one signature they share, and the observation layout.

Every part of a compiled control tick is a numba function of one signature
(:data:`KERNEL_SIGNATURE`)::

    part(a, b, c, d) -> int64        all float64 1-D contiguous arrays

read as ``(inputs, params, state, outputs)``:

* a **law** (``Controller.kernel()`` -> :class:`LawKernel`): ``law(obs,
  params, state, command)`` writes the four commands (currents in A for MR
  dampers, forces in N for an ideal actuator) from the observation; returns 0;
* a **stage** (:class:`StageKernel`): the sensor chain, ``sensors(true_obs,
  params, state, seen_obs)``, writes what the controller sees; the damper lag,
  ``lag(command, params, state, current)``, writes the effective currents;
  return 0;
* an **actuator** (:class:`ActuatorKernel`, two functions of the same
  signature, ``(obs, command, params, force)``): ``check`` returns 1 when the
  Python ``check`` would refuse the four commands (the engine then calls the
  Python ``check`` on them for its exact message), else 0, and writes nothing;
  ``force`` writes the four forces (N, ``f_i > 0`` pushes shoe ``i`` and the
  container apart) at the strokes and rates in ``obs``; returns 0.

``params`` are the part's constants as the Python object holds them when the
run starts (read only); ``state`` its memory between ticks, given at its reset
value and updated in place (a law may also use it as scratch space).  A
compiled loop calls the parts by address (:data:`call_kernel`), so a new part
never needs the loops recompiled.

The observation (``obs``), :data:`OBS_SIZE` float64 values laid out as
``controllers.Observation``: ``t`` (s), ``acc`` (m/s^2), then four each of
``v``, ``vr`` (m/s), ``deflection`` (m), ``deflection_rate`` (m/s), at the
``OBS_*`` offsets.  ``acc`` is NaN on a plant where it costs extra work unless
the law says it reads it (``LawKernel.reads_acc``).

Every kernel is held to its Python reference by the tests; the Python object
stays the reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import types

from hoist_kernels.cache import kernel_jit
from hoist_kernels.indirect import indirect_caller, jit_address

#: Offsets in the observation array (see the module docstring).
OBS_T, OBS_ACC, OBS_V, OBS_VR, OBS_DEFLECTION, OBS_DEFLECTION_RATE = 0, 1, 2, 6, 10, 14
OBS_SIZE = 18

_ARRAY = types.float64[::1]
#: ``part(a, b, c, d) -> int64``: every law, stage and actuator function.
KERNEL_SIGNATURE = types.int64(_ARRAY, _ARRAY, _ARRAY, _ARRAY)

#: Decorator compiling a part for :data:`KERNEL_SIGNATURE` (cached, no fastmath).
#: The three names are one decorator; each says what it compiles.
law_kernel = stage_kernel = actuator_kernel = kernel_jit(KERNEL_SIGNATURE)

#: Intrinsic for compiled loops: ``call_kernel(address, a, b, c, d)``, a part by its address.
call_kernel = indirect_caller(KERNEL_SIGNATURE)


def _float_array(owner: str, name: str, value) -> np.ndarray:
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} = {value!r} is invalid: allowed a 1-D array of numbers") from None
    if arr.ndim != 1:
        raise ValueError(f"{owner}.{name} has shape {arr.shape}: allowed a 1-D array")
    return arr


def kernel_address(fn) -> int:
    """Address of ``fn``'s body compiled for :data:`KERNEL_SIGNATURE` (``TypeError`` if it is not one)."""
    return jit_address(fn, KERNEL_SIGNATURE)


def observation_array(obs) -> np.ndarray:
    """A ``controllers.Observation`` as the kernels see it (float64, :data:`OBS_SIZE`)."""
    out = np.empty(OBS_SIZE)
    out[OBS_T], out[OBS_ACC] = obs.t, obs.acc
    out[OBS_V:OBS_V + 4] = obs.v
    out[OBS_VR:OBS_VR + 4] = obs.vr
    out[OBS_DEFLECTION:OBS_DEFLECTION + 4] = obs.deflection
    out[OBS_DEFLECTION_RATE:OBS_DEFLECTION_RATE + 4] = obs.deflection_rate
    return out


@dataclass
class StageKernel:
    """A compiled stage (sensor chain, damper lag) with its constants and its state at reset.

    ``fn`` must be compiled for :data:`KERNEL_SIGNATURE` (use :data:`stage_kernel`).
    The engine copies ``params`` and ``state`` before a run, so a description can be reused.
    """

    fn: object
    params: np.ndarray
    state: np.ndarray
    address: int = field(init=False)

    def __post_init__(self) -> None:
        owner = type(self).__name__
        self.params = _float_array(owner, "params", self.params)
        self.state = _float_array(owner, "state", self.state)
        self.address = kernel_address(self.fn)

    def stepper(self, size: int = 4):
        """``step(inputs) -> outputs`` (``size`` values) running the kernel from its reset state (tests, debugging)."""
        params, state = self.params.copy(), self.state.copy()

        def step(inputs: np.ndarray) -> np.ndarray:
            out = np.empty(size)
            self.fn(np.ascontiguousarray(inputs, dtype=np.float64), params, state, out)
            return out

        return step


@dataclass
class LawKernel(StageKernel):
    """A compiled law (``fn``, use :data:`law_kernel`) with its constants and its state at reset.

    ``reads_acc`` says whether the law uses ``obs[OBS_ACC]``: on the MuJoCo
    prototype that value costs one extra acceleration stage per tick (the
    acceleration under the forces of the period that just ended), so laws that
    do not read it leave it ``False``; the value is then NaN.
    """

    reads_acc: bool = False


@dataclass
class ActuatorKernel:
    """A compiled actuator: ``check`` and ``force`` (both :data:`actuator_kernel`) with its constants."""

    check: object
    force: object
    params: np.ndarray
    check_address: int = field(init=False)
    force_address: int = field(init=False)

    def __post_init__(self) -> None:
        self.params = _float_array("ActuatorKernel", "params", self.params)
        self.check_address = kernel_address(self.check)
        self.force_address = kernel_address(self.force)
