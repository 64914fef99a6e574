"""The paper's 6-DOF linear model of container and shoes (eqs 1-10).

State ``X = [x_c, theta, x_1..x_4, xdot_c, thetadot, xdot_1..xdot_4]``,
inputs ``U = [f_1..f_4]`` (damper forces, N) and guide excitation
``W = [x_r1..x_r4, xdot_r1..xdot_r4]`` (m, m/s): ``Xdot = A X + B U + R W``.

The matrices are assembled from the deflection map ``delta = S q``
(docs/paper.md §2): buffer forces ``F = k_s delta + c_s deltadot + f`` act on the
generalised coordinates as ``-S^T F`` (virtual work), and each roller adds
``k_r (x_ri - x_i) + c_r (xdot_ri - xdot_i)`` to its shoe.  The tests check
this against the scalar equations written out by hand.

:func:`discretize` is exact for the inputs a run gives: ``U`` held over each
control period (zero-order hold, as a controller commands it) and ``W`` linear
between samples (first-order hold, so the roller path over a step edge is not
turned into a staircase); :mod:`hoist_mj.sim.analytic` steps it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from hoist_mj.model.params import HoistParams

N_Q = 6  # generalised coordinates: x_c, theta, x_1..x_4
N_X = 12
STATE_NAMES = ("x_c", "theta", "x_1", "x_2", "x_3", "x_4",
               "xdot_c", "thetadot", "xdot_1", "xdot_2", "xdot_3", "xdot_4")


def deflection_matrix(params: HoistParams) -> np.ndarray:
    """``S`` (4x6) with buffer deflections ``delta = S q``, + in compression."""
    l1, l2 = params.l_h1, params.l_h2
    return np.array([
        [-1.0, l1, 1.0, 0.0, 0.0, 0.0],    # delta_1 = x_1 - (x_c - l1 theta)
        [1.0, -l1, 0.0, -1.0, 0.0, 0.0],   # delta_2 = (x_c - l1 theta) - x_2
        [-1.0, -l2, 0.0, 0.0, 1.0, 0.0],   # delta_3 = x_3 - (x_c + l2 theta)
        [1.0, l2, 0.0, 0.0, 0.0, -1.0],    # delta_4 = (x_c + l2 theta) - x_4
    ])


def container_point_matrix(params: HoistParams) -> np.ndarray:
    """``G`` (4x6): lateral position of the container at each shoe, ``a = G q``."""
    l1, l2 = params.l_h1, params.l_h2
    g = np.zeros((4, N_Q))
    g[:, 0] = 1.0
    g[:, 1] = [-l1, -l1, l2, l2]
    return g


def second_order(params: HoistParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``M qdd + C qd + K q = Bf f + Kr r + Cr rdot`` (mass, damping, stiffness, input maps)."""
    S = deflection_matrix(params)
    shoes = np.zeros((N_Q, 4))
    shoes[2:, :] = np.eye(4)
    M = np.diag([params.m, params.J] + [params.m_r] * 4)
    K = params.k_s * S.T @ S + params.k_r * shoes @ shoes.T
    C = params.c_s * S.T @ S + params.c_r * shoes @ shoes.T
    return M, C, K, -S.T, shoes


def state_space(params: HoistParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 10: ``(A, B, R)`` of shapes 12x12, 12x4, 12x8."""
    M, C, K, Bf, shoes = second_order(params)
    Minv = np.diag(1.0 / np.diag(M))
    A = np.zeros((N_X, N_X))
    A[:N_Q, N_Q:] = np.eye(N_Q)
    A[N_Q:, :N_Q] = -Minv @ K
    A[N_Q:, N_Q:] = -Minv @ C
    B = np.zeros((N_X, 4))
    B[N_Q:, :] = Minv @ Bf
    R = np.zeros((N_X, 8))
    R[N_Q:, :4] = Minv @ shoes * params.k_r
    R[N_Q:, 4:] = Minv @ shoes * params.c_r
    return A, B, R


def equilibrium(params: HoistParams, x_r: np.ndarray, xd_r: np.ndarray) -> np.ndarray:
    """State ``X`` (12,) at rest on guide faces that displace the rollers by ``x_r`` (m, lab x, (4,)).

    The static solution ``K q = K_r x_r`` with its rate ``qd = K^-1 K_r xd_r`` (the faces moving by
    at ``xd_r``, m/s): a run that starts on displaced faces starts from where the plant sits on them,
    not from the undisplaced rest (which would ring).  Zero excitation gives zero.
    """
    M, C, K, Bf, shoes = second_order(params)
    Kr = params.k_r * shoes
    X = np.zeros(N_X)
    X[:N_Q] = np.linalg.solve(K, Kr @ np.asarray(x_r, dtype=float))
    X[N_Q:] = np.linalg.solve(K, Kr @ np.asarray(xd_r, dtype=float))
    return X


@dataclass(frozen=True)
class Mode:
    frequency_hz: float  # undamped natural frequency
    damping_ratio: float
    shape: np.ndarray  # |mode shape| over the 6 coordinates, normalised to max 1
    energy_share: np.ndarray  # share of the modal kinetic energy per coordinate (sums to 1)

    @property
    def kind(self) -> str:
        """'translation', 'pitch' or 'shoes': where most of the modal energy sits."""
        e = self.energy_share
        if e[0] >= max(e[1], e[2:].sum()):
            return "translation"
        if e[1] >= e[2:].sum():
            return "pitch"
        return "shoes"

    def describe(self) -> str:
        return f"{self.frequency_hz:8.3f} Hz  zeta = {self.damping_ratio:6.3f}  {self.kind}"


def modal_summary(params: HoistParams) -> list[Mode]:
    """Natural frequencies (Hz) and damping ratios of the 6 modes, ascending."""
    A, _, _ = state_space(params)
    eigvals, eigvecs = np.linalg.eig(A)
    masses = np.array([params.m, params.J] + [params.m_r] * 4)
    modes = []
    for lam, vec in zip(eigvals, eigvecs.T):
        if lam.imag < 0:
            continue
        wn = abs(lam)
        zeta = -lam.real / wn if wn > 0 else 1.0
        shape = np.abs(vec[:N_Q])
        # Kinetic energy per coordinate (mass-weighted), so metres and radians compare.
        energy = masses * shape**2
        modes.append(Mode(wn / (2 * np.pi), float(zeta), shape / shape.max(), energy / energy.sum()))
    # Overdamped modes come as two real eigenvalues; keep the slower one of each pair.
    modes.sort(key=lambda md: md.frequency_hz)
    return modes[:N_Q] if len(modes) >= N_Q else modes


def discretize(A: np.ndarray, B: np.ndarray, R: np.ndarray, dt: float):
    """Exact discretisation: U zero-order hold, W first-order hold.

    Returns ``(Phi, Gu, Gw0, Gw1)`` with
    ``x[k+1] = Phi x[k] + Gu u[k] + Gw0 w[k] + Gw1 w[k+1]``.
    """
    n, nu, nw = A.shape[0], B.shape[1], R.shape[1]
    big = np.zeros((n + nu + 2 * nw,) * 2)
    big[:n, :n] = A
    big[:n, n:n + nu] = B
    big[:n, n + nu:n + nu + nw] = R
    big[n + nu:n + nu + nw, n + nu + nw:] = np.eye(nw) / dt  # w' = (w1 - w0)/dt
    E = scipy.linalg.expm(big * dt)
    Phi = E[:n, :n]
    Gu = E[:n, n:n + nu]
    Gw = E[:n, n + nu:n + nu + nw]     # response to w0 held
    Gd = E[:n, n + nu + nw:]           # response to the ramp, per (w1 - w0)
    return Phi, Gu, Gw - Gd, Gd
