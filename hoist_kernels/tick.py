"""One control tick whose commands come from outside the loop: what a plant's ``command_tick`` kernel shares.

The compiled loop (:func:`hoist_kernels.chain.step`) asks a law for the
commands.  A caller that chooses them itself, one tick per call (the
Gymnasium environment, :mod:`hoist_mj.envs`), needs the same tick cut at the
law: each plant's loop module offers ``command_tick`` (the commands given, copied
to ``chain.W_COMMAND``, through :func:`hoist_kernels.chain.actuate`, the forces
applied, the acceleration under them, the period advanced and checked, the
next tick's observation through :func:`hoist_kernels.chain.sense`) and
``observe_tick`` (a tick's observation alone: the first, or the one after the
plant set a tick up in Python), built from the same compiled pieces as its
``run_ticks``.

After the forces are applied, the tick's values go to a **monitor**, a part
of the one signature (:mod:`hoist_kernels.parts`; a ``StageKernel``)::

    monitor(record, params, state, out) -> int64     0: go on; else stop here (the period does not advance)

``record`` (:data:`REC_SIZE` values): the tick number, the acceleration
(m/s^2) under the forces just applied, the four roller forces (N), the four
commands, the four forces (N) and the four true stroke rates (m/s) at the
``REC_*`` offsets.  The environment's monitor scores the tick and watches for
a contact loss (:mod:`hoist_mj.kernels.env_monitor`).

The kernels take the chain, the monitor and the record as one int64 table of
addresses (:func:`pack`; ``X_*`` offsets), so a call from Python unboxes two
arrays, not ten (each costs ~0.2 µs in numba's dispatcher).
"""

from __future__ import annotations

import numpy as np
from numba import carray, types

from hoist_kernels.cache import kernel_jit
from hoist_kernels.indirect import float64_pointer, int64_pointer
from hoist_kernels.parts import StageKernel, call_kernel

#: The record the monitor reads.
REC_K, REC_ACC, REC_ROLLER, REC_COMMAND, REC_FORCE, REC_RATE = 0, 1, 2, 6, 10, 14
REC_SIZE = 18
#: The table of addresses (and sizes) :func:`pack` returns.
X_CHAIN_IW, X_N_CHAIN_IW, X_CHAIN_W, X_N_CHAIN_W, X_MONITOR, X_RECORD, X_PARAMS, X_N_PARAMS, X_STATE, X_N_STATE, \
    X_OUT, X_N_OUT = range(12)
X_SIZE = 12
#: Statuses of a ``command_tick`` beyond each plant's own (0 ok, 1 refused, 2 and 3 the plant's failures).
STOPPED = 4  #: the monitor stopped at this tick (the period did not advance)
LAST = 5  #: the run's last tick (it does not advance past it)
PREPARE = 6  #: advanced and checked; the plant sets the next tick up in Python, then ``observe_tick``


def _address(arr: np.ndarray, dtype) -> tuple[int, int]:
    if arr.dtype != dtype or not arr.flags.c_contiguous or arr.ndim != 1:
        raise TypeError(f"command tick: a buffer of {arr.dtype} {arr.shape}: allowed a 1-D contiguous {dtype} array")
    return arr.ctypes.data, arr.size


def pack(chain_iw: np.ndarray, chain_w: np.ndarray, monitor: StageKernel, record: np.ndarray, params: np.ndarray,
         state: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The table of addresses for a plant's ``command_tick``; the caller keeps every array alive (and in place)."""
    if record.shape != (REC_SIZE,):
        raise ValueError(f"command tick: a record of shape {record.shape}: allowed ({REC_SIZE},)")
    x = np.zeros(X_SIZE, dtype=np.int64)
    x[X_CHAIN_IW], x[X_N_CHAIN_IW] = _address(chain_iw, np.int64)
    x[X_CHAIN_W], x[X_N_CHAIN_W] = _address(chain_w, np.float64)
    x[X_MONITOR] = monitor.address
    x[X_RECORD] = _address(record, np.float64)[0]
    x[X_PARAMS], x[X_N_PARAMS] = _address(params, np.float64)
    x[X_STATE], x[X_N_STATE] = _address(state, np.float64)
    x[X_OUT], x[X_N_OUT] = _address(out, np.float64)
    return x


@kernel_jit(types.int64(types.int64[::1]))
def monitor(x):
    """Call the monitor on the record (its status: 0 go on)."""
    return call_kernel(x[X_MONITOR], carray(float64_pointer(x[X_RECORD]), REC_SIZE),
                       carray(float64_pointer(x[X_PARAMS]), x[X_N_PARAMS]),
                       carray(float64_pointer(x[X_STATE]), x[X_N_STATE]),
                       carray(float64_pointer(x[X_OUT]), x[X_N_OUT]))


@kernel_jit(types.int64[::1](types.int64[::1]))
def chain_iw(x):
    """The chain's ``iw`` as a view without a reference count (see :mod:`hoist_kernels.indirect`)."""
    return carray(int64_pointer(x[X_CHAIN_IW]), x[X_N_CHAIN_IW])


@kernel_jit(types.float64[::1](types.int64[::1]))
def chain_w(x):
    """The chain's ``w`` as a view without a reference count."""
    return carray(float64_pointer(x[X_CHAIN_W]), x[X_N_CHAIN_W])


@kernel_jit(types.float64[::1](types.int64[::1]))
def record(x):
    """The record as a view without a reference count."""
    return carray(float64_pointer(x[X_RECORD]), REC_SIZE)
