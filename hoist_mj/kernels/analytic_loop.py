"""The analytic plant's closed loop as one compiled call: exact ZOH/FOH stepping, the control chain by address.

The same steps as ``hoist_mj.sim.analytic.AnalyticPlant`` driven by the loop,
with the same matrices (``Phi, Gu, Gw0, Gw1`` of
``hoist_mj.model.statespace.discretize``; ``A, B, R``; the deflection and
container-point maps ``S, G``):  each tick ``k`` the read-outs at ``x_k`` with
the forces ``u_(k-1)`` (the acceleration the law sees), the law and the
actuator give ``u_k``, the acceleration under ``u_k`` is recorded, and
``x_(k+1) = Phi x_k + Gu u_k + Gw0 w_k + Gw1 w_(k+1)``.  The products are
written out as loops, so they differ from numpy's (BLAS) only in round-off.
The law, the actuator and the optional sensor chain and damper lag run as one
compiled chain (:func:`hoist_kernels.chain.step`) on the observation built
here, the same chain the prototype's loop runs.

The signals are written into two preallocated arrays, one row per signal:
``scalars`` (:data:`SCALARS`, each ``(n,)``) and ``per_shoe`` (:data:`PER_SHOE`,
each ``(n, 4)``; the tyre force is the roller force on this model, not written
twice); ``stop`` receives ``[status, tick]`` (status 0 finished, 1 the
actuator refused the law's commands at that tick (left in the chain's
buffer), 2 the state became non-finite while advancing to that tick).

The tick is made of two pieces, :func:`read_out` (the read-outs at ``x_k``
into the observation) and :func:`advance` (the state update), which
:func:`command_tick` and :func:`observe_tick` share: the same tick with the
commands given from outside, one tick per call (:mod:`hoist_kernels.tick`;
the Gymnasium environment), on the same arrays given as one table of
addresses (:func:`table`).

The excitation is known in advance, so its share of each update and of the
acceleration is computed for the whole run before the loop
(:func:`excitation_terms`): per tick ``e_k = Gw0 w_k + Gw1 w_(k+1)`` and
``(R w_k)`` at the acceleration row.  The state update is then
``x_(k+1) = M [x_k; u_k] + e_k`` with ``M = [Phi Gu]``, accumulated column by
column (given as ``MT = M.T``).  Sums are grouped differently from numpy's
``Phi x + Gu u + Gw0 w + Gw1 w'`` (BLAS), so the two differ in round-off only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, types

from hoist_kernels import chain, tick
from hoist_kernels.cache import kernel_jit
from hoist_kernels.indirect import float64_pointer, int64_pointer
from hoist_kernels.parts import OBS_ACC, OBS_DEFLECTION, OBS_DEFLECTION_RATE, OBS_T, OBS_V, OBS_VR

#: Rows of ``scalars`` and of ``per_shoe``.
SCALARS = ("x_c", "theta", "v_c", "omega", "acc")
PER_SHOE = ("shoe_x", "shoe_v", "deflection", "deflection_rate", "container_v_at_shoe", "roller_force", "command",
            "damper_force")
_SX, _SV, _DEFL, _RATE, _CONT_V, _ROLLER, _CMD, _FORCE = range(len(PER_SHOE))

_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_A3 = types.float64[:, :, ::1]


@kernel_jit(types.void(_A2, _A2, _A1, _A2, _A2, _A1))
def excitation_terms(Gw0, Gw1, R_acc, W, E, r_acc):
    """``E[k] = Gw0 W[k] + Gw1 W[k+1]`` (the last row left as given, unused) and ``r_acc[k] = R_acc . W[k]``.

    Compiled rather than two numpy products: numpy's BLAS would start threads
    that keep spinning after the call and slow whatever runs next (measured:
    the bare physics right after an analytic run took 1.5x as long).
    """
    n, n_x, n_w = W.shape[0], Gw0.shape[0], W.shape[1]
    for k in range(n):
        a = 0.0
        for j in range(n_w):
            a += R_acc[j] * W[k, j]
        r_acc[k] = a
        if k == n - 1:
            break
        for i in range(n_x):
            e = 0.0
            for j in range(n_w):
                e += Gw0[i, j] * W[k, j]
            for j in range(n_w):
                e += Gw1[i, j] * W[k + 1, j]
            E[k, i] = e


@kernel_jit(types.float64(types.int64, _A2, _A2, _A2, _A2, _A2, _A1, _A1, _A1, _A1, _A1, _A1, _A1))
def read_out(k, A, B, S, G, W, r_acc, side, dt_preload_kr_cr, x, u, obs, roller):
    """The read-outs at ``x_k`` under the forces ``u`` last set into the true observation ``obs`` and the
    four roller forces into ``roller``; returns the acceleration row's state part (``A x``)."""
    n_q = S.shape[1]
    n_x = 2 * n_q
    dt, preload, k_r, c_r = dt_preload_kr_cr[0], dt_preload_kr_cr[1], dt_preload_kr_cr[2], dt_preload_kr_cr[3]
    s1 = 0.0
    for j in range(n_x):
        s1 += A[n_q, j] * x[j]
    s2 = 0.0
    for j in range(4):
        s2 += B[n_q, j] * u[j]
    obs[OBS_T] = k * dt
    obs[OBS_ACC] = s1 + s2 + r_acc[k]
    for i in range(4):
        defl = 0.0
        rate = 0.0
        cont_v = 0.0
        for j in range(n_q):
            defl += S[i, j] * x[j]
            rate += S[i, j] * x[n_q + j]
            cont_v += G[i, j] * x[n_q + j]
        sx, sv = x[2 + i], x[n_q + 2 + i]
        roller[i] = preload + side[i] * (k_r * (W[k, i] - sx) + c_r * (W[k, 4 + i] - sv))
        obs[OBS_V + i] = cont_v
        obs[OBS_VR + i] = cont_v - sv
        obs[OBS_DEFLECTION + i] = defl
        obs[OBS_DEFLECTION_RATE + i] = rate
    return s1


@kernel_jit(types.float64(types.float64, _A2, _A1, types.float64))
def acceleration(s1, B, u, r):
    """The acceleration under the forces ``u`` just set: ``s1`` (:func:`read_out`) + ``B u`` + ``R w``."""
    n_q = (B.shape[0]) // 2
    s2 = 0.0
    for j in range(4):
        s2 += B[n_q, j] * u[j]
    return s1 + s2 + r


@kernel_jit(types.boolean(types.int64, _A2, _A2, _A1, _A1))
def advance(k, MT, E, z, x_new):
    """``x_(k+1) = [Phi Gu] [x_k; u_k] + e_k`` into ``z[:n_x]``, accumulated column by column; False if not finite."""
    n_x = MT.shape[1]
    n_z = MT.shape[0]
    for i in range(n_x):
        x_new[i] = E[k, i]
    for j in range(n_z):
        zj = z[j]
        for i in range(n_x):
            x_new[i] += MT[j, i] * zj
    finite = True
    for i in range(n_x):
        z[i] = x_new[i]
        finite = finite and math.isfinite(x_new[i])
    return finite


@kernel_jit(types.void(types.int64, types.int64, _A2, _A2, _A2, _A2, _A2, _A2, _A2, _A1, _A1, types.int64[::1], _A1,
                       _A1, _A1, _A2, _A3, types.int64[::1]))
def run_ticks(k0, k1, A, B, MT, S, G, W, E, r_acc, side, chain_iw, chain_w, z, dt_preload_kr_cr, scalars, per_shoe,
              stop):
    """Ticks ``k0 .. k1 - 1`` (the last tick of the run, ``scalars.shape[1] - 1``, does not advance).

    ``dt_preload_kr_cr = [dt, preload, k_r, c_r]`` (s, N, N/m, N s/m); ``z = [x; u]`` carries the state and the
    forces last set between calls; ``W[k]`` is the excitation at tick k and
    ``E``, ``r_acc`` its terms (:func:`excitation_terms`); ``chain_iw``, ``chain_w``
    the control chain (:meth:`hoist_kernels.chain.Chain.pack`).
    """
    n_q = S.shape[1]
    n_x = 2 * n_q
    last = scalars.shape[1] - 1
    x = z[:n_x]
    u = z[n_x:]
    x_new = np.empty(n_x)
    roller = np.empty(4)
    # The chain's buffers as views without a reference count: the per-tick call and its slices then
    # make no atomic operation (see hoist_kernels.indirect); the caller keeps both arrays alive.
    chain_iw = carray(int64_pointer(chain_iw.ctypes.data), chain_iw.size)
    chain_w = carray(float64_pointer(chain_w.ctypes.data), chain_w.size)
    obs = chain_w[chain.W_TRUE:chain.W_TRUE + chain.OBS_SIZE]
    command = chain_w[chain.W_COMMAND:chain.W_COMMAND + 4]
    force = chain_w[chain.W_FORCE:chain.W_FORCE + 4]
    for k in range(k0, k1):
        s1 = read_out(k, A, B, S, G, W, r_acc, side, dt_preload_kr_cr, x, u, obs, roller)
        scalars[0, k], scalars[1, k], scalars[2, k], scalars[3, k] = x[0], x[1], x[n_q], x[n_q + 1]
        for i in range(4):
            per_shoe[_SX, k, i] = x[2 + i]
            per_shoe[_SV, k, i] = x[n_q + 2 + i]
            per_shoe[_DEFL, k, i] = obs[OBS_DEFLECTION + i]
            per_shoe[_RATE, k, i] = obs[OBS_DEFLECTION_RATE + i]
            per_shoe[_CONT_V, k, i] = obs[OBS_V + i]
            # (the tyre force is the same on this model: the caller copies it)
            per_shoe[_ROLLER, k, i] = roller[i]
        if chain.step(chain_iw, chain_w) != chain.OK:
            stop[0], stop[1] = 1, k
            return
        for j in range(4):
            u[j] = force[j]
            per_shoe[_CMD, k, j] = command[j]
            per_shoe[_FORCE, k, j] = force[j]
        scalars[4, k] = acceleration(s1, B, u, r_acc[k])
        if k == last:
            break
        if not advance(k, MT, E, z, x_new):
            stop[0], stop[1] = 2, k + 1
            return
    stop[0], stop[1] = 0, k1


#: The table of :func:`table`: addresses of the loop's arrays, then their sizes.
(T_A, T_B, T_MT, T_S, T_G, T_W, T_E, T_R_ACC, T_SIDE, T_PLANT, T_Z, T_X_NEW, T_S1, T_N_Q, T_N_Z, T_ROWS,
 T_LAST) = range(17)
T_SIZE = 17
#: Statuses of :func:`command_tick` besides those of :mod:`hoist_kernels.tick`.
OK, REFUSED, DIVERGED = 0, 1, 2


def table(A, B, MT, S, G, W, E, r_acc, side, dt_preload_kr_cr, z, x_new, s1, last: int) -> np.ndarray:
    """The int64 table of the arrays :func:`command_tick` steps (the caller keeps them alive and in place);
    ``x_new`` (``n_x``) and ``s1`` (5: ``A x`` of the acceleration row and the four roller forces of the tick
    observed last) are its scratch."""
    arrays = (A, B, MT, S, G, W, E, r_acc, side, dt_preload_kr_cr, z, x_new, s1)
    for a in arrays:
        if a.dtype != np.float64 or not a.flags.c_contiguous:
            raise TypeError(f"analytic loop: an array of {a.dtype} {a.shape}: allowed a contiguous float64 array")
    n_q, n_z = S.shape[1], MT.shape[0]
    if (A.shape != (2 * n_q, 2 * n_q) or B.shape != (2 * n_q, 4) or MT.shape != (n_z, 2 * n_q) or G.shape != S.shape
            or W.shape[1] != 8 or E.shape != (W.shape[0], 2 * n_q) or r_acc.shape != (W.shape[0],)
            or z.shape != (n_z,) or x_new.shape != (2 * n_q,) or s1.shape != (5,) or not 0 <= last < W.shape[0]):
        raise ValueError("analytic loop: the arrays' shapes do not fit together")
    t = np.zeros(T_SIZE, dtype=np.int64)
    t[:T_N_Q] = [a.ctypes.data for a in arrays]
    t[T_N_Q], t[T_N_Z], t[T_ROWS], t[T_LAST] = n_q, n_z, W.shape[0], last
    return t


@kernel_jit(types.float64(types.int64, types.int64[::1], types.int64[::1]))
def _observe(k, t, x):
    n_q, n_z, rows = t[T_N_Q], t[T_N_Z], t[T_ROWS]
    n_x = 2 * n_q
    z = carray(float64_pointer(t[T_Z]), n_z)
    chain_w = carray(float64_pointer(x[tick.X_CHAIN_W]), x[tick.X_N_CHAIN_W])
    return read_out(k, carray(float64_pointer(t[T_A]), (n_x, n_x)), carray(float64_pointer(t[T_B]), (n_x, 4)),
                    carray(float64_pointer(t[T_S]), (4, n_q)), carray(float64_pointer(t[T_G]), (4, n_q)),
                    carray(float64_pointer(t[T_W]), (rows, 8)), carray(float64_pointer(t[T_R_ACC]), rows),
                    carray(float64_pointer(t[T_SIDE]), 4), carray(float64_pointer(t[T_PLANT]), 4), z[:n_x], z[n_x:],
                    chain_w[chain.W_TRUE:chain.W_TRUE + chain.OBS_SIZE], carray(float64_pointer(t[T_S1] + 8), 4))


@kernel_jit(types.void(types.int64, types.int64[::1], types.int64[::1]))
def observe_tick(k, t, x):
    """Tick ``k``'s observation (:func:`read_out`) and what the law would see of it
    (:func:`hoist_kernels.chain.sense`), for a caller choosing the commands (:mod:`hoist_kernels.tick`)."""
    s1 = carray(float64_pointer(t[T_S1]), 5)
    s1[0] = _observe(k, t, x)
    chain.sense(carray(int64_pointer(x[tick.X_CHAIN_IW]), x[tick.X_N_CHAIN_IW]),
                carray(float64_pointer(x[tick.X_CHAIN_W]), x[tick.X_N_CHAIN_W]))


@kernel_jit(types.int64(types.int64, types.int64[::1], types.int64[::1], types.float64[::1]))
def command_tick(k, t, x, commands):
    """Tick ``k`` with the four ``commands`` (copied to the chain's ``W_COMMAND``; its observation made by the
    previous call), then the state update and tick ``k + 1``'s observation; the status (:mod:`hoist_kernels.tick`).

    :data:`REFUSED`: the actuator refused the commands (nothing done, no state changed); :data:`tick.STOPPED`:
    the monitor stopped here (not advanced); :data:`tick.LAST`: the run's last tick (not advanced);
    :data:`DIVERGED`: the state into tick ``k + 1`` is not finite; else :data:`OK`.
    """
    chain_iw = carray(int64_pointer(x[tick.X_CHAIN_IW]), x[tick.X_N_CHAIN_IW])
    chain_w = carray(float64_pointer(x[tick.X_CHAIN_W]), x[tick.X_N_CHAIN_W])
    command = chain_w[chain.W_COMMAND:chain.W_COMMAND + 4]
    for i in range(4):
        command[i] = commands[i]
    if chain.actuate(chain_iw, chain_w) != chain.OK:
        return REFUSED
    n_q, n_z, rows = t[T_N_Q], t[T_N_Z], t[T_ROWS]
    n_x = 2 * n_q
    z = carray(float64_pointer(t[T_Z]), n_z)
    u = z[n_x:]
    obs = chain_w[chain.W_TRUE:chain.W_TRUE + chain.OBS_SIZE]
    force = chain_w[chain.W_FORCE:chain.W_FORCE + 4]
    for j in range(4):
        u[j] = force[j]
    s1 = carray(float64_pointer(t[T_S1]), 5)
    rec = carray(float64_pointer(x[tick.X_RECORD]), tick.REC_SIZE)
    rec[tick.REC_K] = k
    rec[tick.REC_ACC] = acceleration(s1[0], carray(float64_pointer(t[T_B]), (n_x, 4)), u,
                                     carray(float64_pointer(t[T_R_ACC]), rows)[k])
    for i in range(4):
        rec[tick.REC_ROLLER + i] = s1[1 + i]
        rec[tick.REC_COMMAND + i] = command[i]
        rec[tick.REC_FORCE + i] = force[i]
        rec[tick.REC_RATE + i] = obs[OBS_DEFLECTION_RATE + i]
    if tick.monitor(x) != 0:
        return tick.STOPPED
    if k == t[T_LAST]:
        return tick.LAST
    if not advance(k, carray(float64_pointer(t[T_MT]), (n_z, n_x)), carray(float64_pointer(t[T_E]), (rows, n_x)), z,
                   carray(float64_pointer(t[T_X_NEW]), n_x)):
        return DIVERGED
    s1[0] = _observe(k + 1, t, x)
    chain.sense(chain_iw, chain_w)
    return OK
