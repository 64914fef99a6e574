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

from hoist_kernels import chain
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
    n_z = MT.shape[0]
    last = scalars.shape[1] - 1
    dt, preload, k_r, c_r = dt_preload_kr_cr[0], dt_preload_kr_cr[1], dt_preload_kr_cr[2], dt_preload_kr_cr[3]
    x = z[:n_x]
    u = z[n_x:]
    x_new = np.empty(n_x)
    # The chain's buffers as views without a reference count: the per-tick call and its slices then
    # make no atomic operation (see hoist_kernels.indirect); the caller keeps both arrays alive.
    chain_iw = carray(int64_pointer(chain_iw.ctypes.data), chain_iw.size)
    chain_w = carray(float64_pointer(chain_w.ctypes.data), chain_w.size)
    obs = chain_w[chain.W_TRUE:chain.W_TRUE + chain.OBS_SIZE]
    command = chain_w[chain.W_COMMAND:chain.W_COMMAND + 4]
    force = chain_w[chain.W_FORCE:chain.W_FORCE + 4]
    for k in range(k0, k1):
        # Read-outs at x_k under the forces last set (acc row of A x + B u + R w).
        s1 = 0.0
        for j in range(n_x):
            s1 += A[n_q, j] * x[j]
        s2 = 0.0
        for j in range(4):
            s2 += B[n_q, j] * u[j]
        obs[OBS_T] = k * dt
        obs[OBS_ACC] = s1 + s2 + r_acc[k]
        scalars[0, k], scalars[1, k], scalars[2, k], scalars[3, k] = x[0], x[1], x[n_q], x[n_q + 1]
        for i in range(4):
            defl = 0.0
            rate = 0.0
            cont_v = 0.0
            for j in range(n_q):
                defl += S[i, j] * x[j]
                rate += S[i, j] * x[n_q + j]
                cont_v += G[i, j] * x[n_q + j]
            sx, sv = x[2 + i], x[n_q + 2 + i]
            roller = preload + side[i] * (k_r * (W[k, i] - sx) + c_r * (W[k, 4 + i] - sv))
            per_shoe[_SX, k, i] = sx
            per_shoe[_SV, k, i] = sv
            per_shoe[_DEFL, k, i] = defl
            per_shoe[_RATE, k, i] = rate
            per_shoe[_CONT_V, k, i] = cont_v
            per_shoe[_ROLLER, k, i] = roller  # (the tyre force is the same on this model: the caller copies it)
            obs[OBS_V + i] = cont_v
            obs[OBS_VR + i] = cont_v - sv
            obs[OBS_DEFLECTION + i] = defl
            obs[OBS_DEFLECTION_RATE + i] = rate
        if chain.step(chain_iw, chain_w) != chain.OK:
            stop[0], stop[1] = 1, k
            return
        for j in range(4):
            u[j] = force[j]
            per_shoe[_CMD, k, j] = command[j]
            per_shoe[_FORCE, k, j] = force[j]
        s2 = 0.0
        for j in range(4):
            s2 += B[n_q, j] * u[j]
        scalars[4, k] = s1 + s2 + r_acc[k]
        if k == last:
            break
        # x_(k+1) = [Phi Gu] [x_k; u_k] + e_k, accumulated column by column.
        for i in range(n_x):
            x_new[i] = E[k, i]
        for j in range(n_z):
            zj = z[j]
            for i in range(n_x):
                x_new[i] += MT[j, i] * zj
        finite = True
        for i in range(n_x):
            x[i] = x_new[i]
            finite = finite and math.isfinite(x_new[i])
        if not finite:
            stop[0], stop[1] = 2, k + 1
            return
    stop[0], stop[1] = 0, k1
