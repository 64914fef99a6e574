"""The MuJoCo prototype's closed loop as compiled calls: MuJoCo's own step functions, the control chain, the record.

:func:`run_ticks` steps ticks ``k0 .. k1 - 1`` in one call, calling MuJoCo's C
functions by address (:mod:`hoist_kernels.indirect`; the same library the
Python bindings loaded, :func:`hoist_mj.sim.mujoco_api.step_functions`), in the order the Python
engine's calls amount to, so both engines give the same numbers to the last
bit.  Each tick ``k``:

1. (``k > 0``) the checks of the period that led here, as ``Prototype.advance``
   makes them after its steps: MuJoCo's bad-qpos/qvel/qacc warning counters,
   then the clearance bounds on the container's ``x_c`` and ``theta``;
2. ``mj_step1`` (position and velocity stages at ``t_k``, their sensors), and
   for a law that reads the acceleration ``mj_forwardSkip`` from the velocity
   stage: the acceleration under the forces of the period that just ended;
3. the observation from ``sensordata`` (addresses found by name once), the
   control chain (:func:`hoist_kernels.chain.step`: sensors, law, check, lag,
   forces), the four forces into ``ctrl``, the commands and forces into ``out``;
4. ``mj_step2`` (the acceleration stage and its sensors under the new forces,
   then the integrator), every sensor into row ``k`` of ``hist``; on the last
   tick the acceleration stage only (the run does not advance past it);
5. ``mj_step`` for the remaining physics substeps of the period, with sensors
   disabled (nothing reads them inside a period; the dynamics never read
   sensors, so the state is the same to the last bit) when the address of the
   model's ``opt.disableflags`` is known (:func:`hoist_mj.sim.mujoco_api.disableflags_address`), and
   restored before the call returns.

The tick is made of pieces (:func:`observe`, :func:`set_forces`,
:func:`accelerate`, :func:`integrate`, :func:`rest_of_period`, :func:`check_period`) that
:func:`command_tick` and :func:`observe_tick` share: the same tick with the
commands given from outside, one tick per call (:mod:`hoist_kernels.tick`; the
Gymnasium environment).  That tick needs the acceleration and the roller forces
before it decides whether to advance (a contact loss ends an episode there),
so it makes the acceleration stage first and then only the rest of
``mj_step2`` (``mj_checkAcc``, ``mj_implicit``), as ``Prototype.advance`` does
after ``acceleration()``: the same numbers, no stage computed twice.

``k0 == k1`` makes only the checks of tick ``k0``.  The Python driver
(``Prototype.compiled``) calls it in chunks: between chunks it sets up ticks
(a guide window, a hoisting cycle: ``Prototype.prepare_tick``), reports
progress and lets Ctrl-C through.

Layouts (named offsets below): ``iw`` (int64): MuJoCo's model and data
addresses, the step functions' addresses, the ``disableflags`` address and
the sensor bit, the velocity stage's number, whether the law reads the
acceleration, the substeps after the first, whether the integrator is
implicit, the buffers' addresses and sizes
(``sensordata``, ``ctrl``, ``qpos``, the warning counters, ``hist``, ``out``),
the sensor addresses (acceleration; per shoe container velocity at the shoe,
shoe lab velocity, buffer deflection and its rate), the four damper actuator
ids, the three fatal warnings' indices, the ``qpos`` addresses of ``x_c`` and
``theta``, the last tick, and the four roller-force sensor addresses; ``w`` (float64): control period (s), the
clearance limits of ``x_c`` (m) and ``theta`` (rad).  Whoever calls keeps the
buffers alive.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, types

from hoist_kernels import chain, tick
from hoist_kernels.cache import kernel_jit
from hoist_kernels.indirect import call_c_md, call_c_mdii, float64_pointer, int32_pointer, int64_pointer
from hoist_kernels.parts import OBS_ACC, OBS_DEFLECTION, OBS_DEFLECTION_RATE, OBS_T, OBS_V, OBS_VR

# iw
I_MODEL, I_DATA, I_STEP1, I_STEP2, I_STEP, I_FORWARD_SKIP = range(6)
I_FLAGS, I_SENSOR_BIT, I_VEL_STAGE, I_READS_ACC, I_REST = range(6, 11)
I_SD, I_N_SD, I_CTRL_BUF, I_N_CTRL, I_QPOS, I_N_QPOS, I_WARN, I_N_WARN, I_WARN_STRIDE, I_HIST, I_OUT = range(11, 22)
I_ACC = 22
I_CONT_V, I_SHOE_V, I_DEFLECTION, I_DEFLECTION_RATE, I_CTRL = 23, 27, 31, 35, 39
I_WARNINGS, I_QPOS_X, I_QPOS_THETA, I_LAST = 43, 46, 47, 48
I_CHECK_ACC, I_IMPLICIT_FN, I_IMPLICIT, I_ROLLER = 49, 50, 51, 52
IW_SIZE = 56
# w
W_DT, W_LIMIT_X, W_LIMIT_THETA = range(3)
W_SIZE = 3
#: Status of :func:`run_ticks` (``stop[0]``: the tick it stopped at).
OK, REFUSED, WARNING, OUT_OF_BOUNDS = 0, 1, 2, 3
def _buffer(arr: np.ndarray, dtype) -> tuple[int, int]:
    if arr.dtype != dtype or not arr.flags.c_contiguous:
        raise TypeError(f"prototype loop: a buffer of {arr.dtype} {arr.shape}: allowed a contiguous {dtype} array")
    return arr.ctypes.data, arr.size


def layout(model, data, functions: dict[str, int], flags_address: int, sensor_bit: int, vel_stage: int,
           reads_acc: bool, rest: int, acc: int, cont_v, shoe_v, deflection, deflection_rate, dampers, warnings,
           qpos_x: int, qpos_theta: int, limit_x: float, limit_theta: float, dt: float, hist: np.ndarray | None,
           out: np.ndarray | None, *, implicit: bool, roller=(0, 0, 0, 0), last: int | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """``(iw, w)`` for :func:`run_ticks` (the module docstring); ``hist`` ``(n, nsensordata)``, ``out`` ``(n, 8)``.

    For :func:`command_tick` (which records nothing) ``hist`` and ``out`` are ``None`` and ``last`` is
    the run's last tick; ``roller``: the roller-force sensor addresses it reads.
    """
    iw = np.zeros(IW_SIZE, dtype=np.int64)
    iw[I_MODEL], iw[I_DATA] = model._address, data._address
    for slot, name in ((I_STEP1, "mj_step1"), (I_STEP2, "mj_step2"), (I_STEP, "mj_step"),
                       (I_FORWARD_SKIP, "mj_forwardSkip"), (I_CHECK_ACC, "mj_checkAcc"),
                       (I_IMPLICIT_FN, "mj_implicit")):
        iw[slot] = functions[name]
    iw[I_IMPLICIT] = int(bool(implicit))
    iw[I_ROLLER:I_ROLLER + 4] = roller
    iw[I_FLAGS], iw[I_SENSOR_BIT], iw[I_VEL_STAGE] = flags_address, sensor_bit, vel_stage
    iw[I_READS_ACC], iw[I_REST] = int(reads_acc), rest
    iw[I_SD], iw[I_N_SD] = _buffer(data.sensordata, np.float64)
    iw[I_CTRL_BUF], iw[I_N_CTRL] = _buffer(data.ctrl, np.float64)
    iw[I_QPOS], iw[I_N_QPOS] = _buffer(data.qpos, np.float64)
    if hist is None or out is None:
        if hist is not out or last is None or last < 0:
            raise ValueError("prototype loop: without hist and out (a command tick), give last >= 0")
        iw[I_LAST] = last
    else:
        if hist.shape != (out.shape[0], data.sensordata.size) or out.shape[1:] != (8,):
            raise ValueError(f"prototype loop: hist {hist.shape} and out {out.shape}: allowed (n, "
                             f"{data.sensordata.size}) and (n, 8)")
        iw[I_HIST] = _buffer(hist, np.float64)[0]
        iw[I_OUT] = _buffer(out, np.float64)[0]
        iw[I_LAST] = out.shape[0] - 1
    # The counters are one field of an array of structs: its first address and stride.
    number = data.warning.number
    if number.dtype != np.int32 or number.ndim != 1 or number.strides[0] % 4:
        raise TypeError(f"prototype loop: warning counters of {number.dtype}, strides {number.strides}: allowed "
                        "int32 with a stride of whole int32")
    iw[I_WARN], iw[I_N_WARN], iw[I_WARN_STRIDE] = number.ctypes.data, number.size, number.strides[0] // 4
    iw[I_ACC] = acc
    for start, values in ((I_CONT_V, cont_v), (I_SHOE_V, shoe_v), (I_DEFLECTION, deflection),
                          (I_DEFLECTION_RATE, deflection_rate), (I_CTRL, dampers)):
        iw[start:start + 4] = values
    iw[I_WARNINGS:I_WARNINGS + 3] = warnings
    iw[I_QPOS_X], iw[I_QPOS_THETA] = qpos_x, qpos_theta
    w = np.zeros(W_SIZE)
    w[W_DT], w[W_LIMIT_X], w[W_LIMIT_THETA] = dt, limit_x, limit_theta
    return iw, w


@kernel_jit(types.int64(types.int64[::1], types.float64[::1]))
def check_period(iw, w):
    """The checks ``Prototype.advance`` makes after a period: warnings, then bounds (:data:`OK` if passed)."""
    stride = iw[I_WARN_STRIDE]
    counters = carray(int32_pointer(iw[I_WARN]), (iw[I_N_WARN] - 1) * stride + 1)
    for j in range(3):
        if counters[iw[I_WARNINGS + j] * stride] > 0:
            return WARNING
    qpos = carray(float64_pointer(iw[I_QPOS]), iw[I_N_QPOS])
    if not (abs(qpos[iw[I_QPOS_X]]) < w[W_LIMIT_X] and abs(qpos[iw[I_QPOS_THETA]]) < w[W_LIMIT_THETA]):
        return OUT_OF_BOUNDS
    return OK


@kernel_jit(types.void(types.int64, types.int64[::1], types.float64[::1], types.float64[::1]))
def observe(k, iw, w, obs):
    """Tick ``k``'s start: ``mj_step1`` (and, if the law reads it, the acceleration under the previous
    forces), the true observation into ``obs``."""
    m, d = iw[I_MODEL], iw[I_DATA]
    sd = carray(float64_pointer(iw[I_SD]), iw[I_N_SD])
    call_c_md(iw[I_STEP1], m, d)
    if iw[I_READS_ACC] != 0:  # the acceleration at t_k under the previous forces, as an accelerometer gives it
        call_c_mdii(iw[I_FORWARD_SKIP], m, d, iw[I_VEL_STAGE], 0)
        obs[OBS_ACC] = sd[iw[I_ACC]]
    obs[OBS_T] = k * w[W_DT]
    for i in range(4):
        v = sd[iw[I_CONT_V + i]]
        obs[OBS_V + i] = v
        obs[OBS_VR + i] = v - sd[iw[I_SHOE_V + i]]
        obs[OBS_DEFLECTION + i] = sd[iw[I_DEFLECTION + i]]
        obs[OBS_DEFLECTION_RATE + i] = sd[iw[I_DEFLECTION_RATE + i]]


@kernel_jit(types.void(types.int64[::1], types.float64[::1]))
def set_forces(iw, force):
    """The four forces into ``ctrl``."""
    ctrl = carray(float64_pointer(iw[I_CTRL_BUF]), iw[I_N_CTRL])
    for i in range(4):
        ctrl[iw[I_CTRL + i]] = force[i]


@kernel_jit(types.void(types.int64[::1]))
def accelerate(iw):
    """The acceleration stage and its sensors under the forces set (``mj_forwardSkip`` from the velocity
    stage): every sensor of the tick is current."""
    call_c_mdii(iw[I_FORWARD_SKIP], iw[I_MODEL], iw[I_DATA], iw[I_VEL_STAGE], 0)


@kernel_jit(types.void(types.int64[::1], types.int64))
def integrate(iw, accelerated):
    """The rest of the first physics step after :func:`set_forces`, as ``Prototype.advance``: its
    acceleration stage (and sensors) and integration, ``mj_step2``; after :func:`accelerate` with an
    implicit integrator only the last part of it, ``mj_checkAcc`` and ``mj_implicit``."""
    m, d = iw[I_MODEL], iw[I_DATA]
    if accelerated != 0 and iw[I_IMPLICIT] != 0:
        call_c_md(iw[I_CHECK_ACC], m, d)
        call_c_md(iw[I_IMPLICIT_FN], m, d)
    else:
        call_c_md(iw[I_STEP2], m, d)


@kernel_jit(types.void(types.int64[::1]))
def rest_of_period(iw):
    """``mj_step`` for the substeps after the first, with sensors disabled when the flags' address is known
    (restored after)."""
    m, d = iw[I_MODEL], iw[I_DATA]
    rest = iw[I_REST]
    if rest:
        quiet = iw[I_FLAGS] != 0  # the flags' address is known (else the substeps compute their sensors)
        saved = 0
        if quiet:
            flags = carray(int32_pointer(iw[I_FLAGS]), 1)
            saved = flags[0]
            flags[0] = saved | iw[I_SENSOR_BIT]
        for _ in range(rest):
            call_c_md(iw[I_STEP], m, d)
        if quiet:
            flags = carray(int32_pointer(iw[I_FLAGS]), 1)
            flags[0] = saved


@kernel_jit(types.int64(types.int64, types.int64, types.int64[::1], types.float64[::1], types.int64[::1],
                        types.float64[::1], types.int64[::1]))
def run_ticks(k0, k1, iw, w, chain_iw, chain_w, stop):
    """Ticks ``k0 .. k1 - 1`` (``k0 == k1``: only tick ``k0``'s checks); the status, ``stop[0]`` the tick reached.

    :data:`WARNING` or :data:`OUT_OF_BOUNDS`: the period that led to tick
    ``stop[0]`` failed (nothing of that tick done); :data:`REFUSED`: the actuator
    refused the law's commands at tick ``stop[0]`` (left in the chain's buffer).
    """
    n_sd = iw[I_N_SD]
    last = iw[I_LAST]
    sd = carray(float64_pointer(iw[I_SD]), n_sd)
    hist = carray(float64_pointer(iw[I_HIST]), (last + 1, n_sd))
    out = carray(float64_pointer(iw[I_OUT]), (last + 1, 8))
    # The chain's buffers as views without a reference count (no atomic operation per tick).
    chain_iw = carray(int64_pointer(chain_iw.ctypes.data), chain_iw.size)
    chain_w = carray(float64_pointer(chain_w.ctypes.data), chain_w.size)
    obs = chain_w[chain.W_TRUE:chain.W_TRUE + chain.OBS_SIZE]
    command = chain_w[chain.W_COMMAND:chain.W_COMMAND + 4]
    force = chain_w[chain.W_FORCE:chain.W_FORCE + 4]
    obs[OBS_ACC] = math.nan
    for k in range(k0, max(k1, k0 + 1)):
        if k > 0:
            status = check_period(iw, w)
            if status != OK:
                stop[0] = k
                return status
        if k == k1:  # checks only
            break
        observe(k, iw, w, obs)
        if chain.step(chain_iw, chain_w) != chain.OK:
            stop[0] = k
            return REFUSED
        for i in range(4):
            out[k, i] = command[i]
            out[k, 4 + i] = force[i]
        set_forces(iw, force)
        if k == last:  # the run does not advance past its last tick: the acceleration stage only
            accelerate(iw)
            hist[k, :] = sd
            break
        integrate(iw, 0)  # mj_step2 (its acceleration stage computes the tick's last sensors)
        hist[k, :] = sd  # every sensor at t_k, the acceleration stage under the forces just set
        rest_of_period(iw)
    stop[0] = k1
    return OK


@kernel_jit(types.void(types.int64, types.int64[::1], types.float64[::1], types.int64[::1]))
def observe_tick(k, iw, w, x):
    """Tick ``k``'s observation (:func:`observe`) and what the law would see of it
    (:func:`hoist_kernels.chain.sense`), for a caller choosing the commands (:mod:`hoist_kernels.tick`)."""
    chain_iw = carray(int64_pointer(x[tick.X_CHAIN_IW]), x[tick.X_N_CHAIN_IW])
    chain_w = carray(float64_pointer(x[tick.X_CHAIN_W]), x[tick.X_N_CHAIN_W])
    observe(k, iw, w, chain_w[chain.W_TRUE:chain.W_TRUE + chain.OBS_SIZE])
    chain.sense(chain_iw, chain_w)


@kernel_jit(types.int64(types.int64, types.int64, types.int64[::1], types.float64[::1], types.int64[::1],
                        types.float64[::1]))
def command_tick(k, prepare, iw, w, x, commands):
    """Tick ``k`` with the four ``commands`` (copied to the chain's ``W_COMMAND``; its observation made by the
    previous call), then the period into tick ``k + 1`` and that tick's observation; the status
    (:mod:`hoist_kernels.tick`).

    :data:`REFUSED`: the actuator refused the commands (nothing done, no state changed).  Else the forces
    are applied and the record goes to the monitor (:data:`tick.STOPPED` if it stops: not advanced);
    :data:`tick.LAST` on the run's last tick (not advanced); :data:`WARNING`, :data:`OUT_OF_BOUNDS`: the
    period into tick ``k + 1`` failed its checks; ``prepare`` (the plant sets each tick up in Python):
    :data:`tick.PREPARE` after the checks, the observation left to :func:`observe_tick`; else :data:`OK`.
    """
    chain_iw = carray(int64_pointer(x[tick.X_CHAIN_IW]), x[tick.X_N_CHAIN_IW])
    chain_w = carray(float64_pointer(x[tick.X_CHAIN_W]), x[tick.X_N_CHAIN_W])
    command = chain_w[chain.W_COMMAND:chain.W_COMMAND + 4]
    for i in range(4):
        command[i] = commands[i]
    if chain.actuate(chain_iw, chain_w) != chain.OK:
        return REFUSED
    obs = chain_w[chain.W_TRUE:chain.W_TRUE + chain.OBS_SIZE]
    force = chain_w[chain.W_FORCE:chain.W_FORCE + 4]
    set_forces(iw, force)
    accelerate(iw)  # the tick's acceleration and roller forces, before deciding whether to advance
    sd = carray(float64_pointer(iw[I_SD]), iw[I_N_SD])
    rec = carray(float64_pointer(x[tick.X_RECORD]), tick.REC_SIZE)
    rec[tick.REC_K] = k
    rec[tick.REC_ACC] = sd[iw[I_ACC]]
    for i in range(4):
        rec[tick.REC_ROLLER + i] = sd[iw[I_ROLLER + i]]
        rec[tick.REC_COMMAND + i] = command[i]
        rec[tick.REC_FORCE + i] = force[i]
        rec[tick.REC_RATE + i] = obs[OBS_DEFLECTION_RATE + i]
    if tick.monitor(x) != 0:
        return tick.STOPPED
    if k == iw[I_LAST]:
        return tick.LAST
    integrate(iw, 1)
    rest_of_period(iw)
    status = check_period(iw, w)
    if status != OK:
        return status
    if prepare != 0:
        return tick.PREPARE
    observe(k + 1, iw, w, obs)
    chain.sense(chain_iw, chain_w)
    return OK
