"""Clipped-optimal control (Dyke et al. 1996): an LQR on the analytic model, its forces clipped to on-off currents.

Design (once, in the constructor).  The paper's 6-DOF linear model
(``hoist_mj.model.statespace.state_space``), discretised exactly at the control
period ``T`` with the damper forces held over each period (as the loop holds
them).  The cost, per tick ``k``,

    J = Σ_k (a_k / acc_scale)² + Σ_k Σ_i (f_i,k / force_scale)²,

penalises the container's lateral acceleration at its centre of mass ``a_k``
(m/s², the quantity the paper's Table 5 reports, sampled as the run records it:
under the force just applied, ``a_k = C x_k + D u_k``, so the cost has a
state-input cross term) and the four damper forces (N).  Weights follow
Bryson's rule (Bryson & Ho 1975): each term divided by the largest value one
would accept, ``acc_scale = 0.1 m/s²`` (the order of the RMS the paper's best
controller leaves) and ``force_scale`` = the damper's capacity (~1.7 kN at 1 A
and 0.2 m/s, ``controllers.pid.default_integral_limit``).  Only their ratio
shapes the gain.  ``scipy.linalg.solve_discrete_are`` gives the full-state gain
``K`` (4x12): ``f_c = -K X``.

What the observation gives, and what the law drops.  The controller sees, per
shoe, the container velocity ``V_i``, the relative velocity ``V_r,i`` and the
buffer deflection ``δ_i``.  The four ``V_i`` give ``ẋ_c`` and ``θ̇`` (least
squares over ``V = G q̇``), ``V_i − V_r,i`` the shoe velocities, and ``δ_i`` the
shoe positions relative to the container: all six velocities and the four
buffer deflections.  Not the container's own pose ``(x_c, θ)``: it only shows
through the roller tyres' compression against a guide whose position (the
fault) is unknown, so no observation field contains it.  The law therefore
writes the state as ``X = T [x_c, θ, δ_1..δ_4, q̇]`` and keeps the gain on the
observable part, ``f_c = -K_δ δ - K_q̇ q̇``: the LQR's feedback on a rigid
displacement of container and shoes together against the rollers
(``dropped_gain``) is dropped.  This is the simplest honest choice: no
estimator, no guessed guide position; it is not the optimal output feedback,
and the tests only check what it claims — that on the linear model the
unclipped reduced law (an active actuator applying ``f_c``) is stable, and
that the clipped law reduces the acceleration against no damper.

Clipping (Dyke et al. 1996, eq 10).  A damper cannot be commanded a force,
only a current; full current where the measured damper force ``f_i`` and the
desired ``f_c,i`` share a sign and ``|f_c,i| > |f_i|``, i.e.
``(f_c,i − f_i) f_i > 0``, else 0 A.  ``f_i`` is what a load cell on damper ``i``
would read at the tick: the tanh model (``hoist_mj.model.mr_damper``) at the current
commanded last tick (0 A after ``reset()``) and the present stroke and stroke
rate — exactly the force the plant holds until the new command, with the
damper following its command within a tick.  (With a damper lag the loop
would have to supply the lagged force instead; see ``hoist_mj.model.damper_dynamics``.)

References: S. J. Dyke, B. F. Spencer Jr., M. K. Sain, J. D. Carlson,
"Modeling and control of magnetorheological dampers for seismic response
reduction", Smart Materials and Structures 5 (1996) 565-575; A. E. Bryson,
Y.-C. Ho, Applied Optimal Control (1975), for the weighting rule.
"""

from __future__ import annotations

import numpy as np

from hoist_mj.model import mr_damper
from hoist_mj.model.guide import shoe_side_signs
from hoist_mj.model.params import HoistParams, Scenario

from .base import CURRENT_MAX, CURRENT_MIN, N_SHOES, Controller, Observation, check_positive
from .pid import default_integral_limit

#: Default Bryson scale of the container acceleration (m/s^2).
ACC_SCALE = 0.1
#: Generalised coordinates of the linear model: x_c, theta, x_1..x_4.
N_Q = 6

# hoist_mj.model.statespace and scipy are imported inside the design functions: they
# cost ~0.4 s to import, and only a ClippedOptimal being built needs them.


def pose_coordinates(hoist: HoistParams) -> np.ndarray:
    """``T`` (12x12) with ``X = T [x_c, θ, δ_1..δ_4, ẋ_c, θ̇, ẋ_1..ẋ_4]``.

    Shoe positions from the container pose and the buffer deflections:
    ``x_i = a_i(x_c, θ) + s_i δ_i`` (``a = G q``, side signs ``s``; the inverse
    of ``δ = S q`` in ``hoist_mj.model.statespace``).
    """
    from hoist_mj.model.statespace import container_point_matrix

    t = np.eye(2 * N_Q)
    t[2:N_Q, :2] = container_point_matrix(hoist)[:, :2]
    t[2:N_Q, 2:N_Q] = np.diag(shoe_side_signs())
    return t


def lqr_gain(hoist: HoistParams, control_period: float, acc_scale: float, force_scale: float) -> np.ndarray:
    """Full-state discrete LQR gain ``K`` (4x12, N per state unit) for the cost in the module docstring.

    Raises ``ValueError`` naming the weights when the Riccati equation has no
    stabilising solution in floating point (an extreme weight ratio).
    """
    import scipy.linalg

    from hoist_mj.model.statespace import discretize, state_space

    A, B, R = state_space(hoist)
    phi, gu, _, _ = discretize(A, B, R, control_period)
    c, d = A[N_Q:N_Q + 1, :], B[N_Q:N_Q + 1, :]  # a = C x + D u (container lateral acceleration)
    # The cost times acc_scale^2: same gain, and the Riccati solver stays well
    # conditioned (with the weights as written it fails for ratios ~2e5 kg).
    rho = acc_scale / force_scale
    q, s, r = c.T @ c, c.T @ d, d.T @ d + rho * rho * np.eye(B.shape[1])
    try:
        p = scipy.linalg.solve_discrete_are(phi, gu, q, r, s=s)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f"ClippedOptimal: acc_scale = {acc_scale:g} m/s^2 and force_scale = {force_scale:g} N "
                         f"give a Riccati equation with no stabilising solution ({exc}); allowed weights for "
                         "which it has one (force_scale/acc_scale from 1e-2 to 1e10 kg does on the default hoist)"
                         ) from None
    k = np.linalg.solve(r + gu.T @ p @ gu, gu.T @ p @ phi + s.T)
    if not np.all(np.isfinite(k)) or np.max(np.abs(np.linalg.eigvals(phi - gu @ k))) >= 1.0:
        raise ValueError(f"ClippedOptimal: acc_scale = {acc_scale:g} m/s^2 and force_scale = {force_scale:g} N "
                         "give no stabilising LQR gain")
    return k


def observation_map(hoist: HoistParams) -> np.ndarray:
    """``M`` (6x8): generalised velocities ``q̇ = M [V_1..V_4, V_r,1..V_r,4]``.

    ``[ẋ_c, θ̇]`` by least squares over ``V = G_pose [ẋ_c, θ̇]`` (exact for a
    rigid container), shoe velocities ``ẋ_i = V_i − V_r,i``.
    """
    from hoist_mj.model.statespace import container_point_matrix

    g_pose = container_point_matrix(hoist)[:, :2]
    m = np.zeros((N_Q, 2 * N_SHOES))
    m[:2, :N_SHOES] = np.linalg.pinv(g_pose)
    m[2:, :N_SHOES] = np.eye(N_SHOES)
    m[2:, N_SHOES:] = -np.eye(N_SHOES)
    return m


class ClippedOptimal(Controller):
    """LQR desired forces from the observable state, clipped to 0 or 1 A (Dyke et al. 1996).

    Parameters
    ----------
    config : hoist_mj.model.params.Config, optional
        The hoist the LQR is designed on and the control period; default the
        default hoist and ``Scenario().control_period``.
    acc_scale : float
        Bryson scale of the container acceleration (m/s², > 0), default 0.1.
    force_scale : float, optional
        Bryson scale of each damper force (N, > 0); default the damper's capacity
        (``controllers.pid.default_integral_limit``).

    Attributes
    ----------
    full_gain : (4, 12) LQR gain on ``X`` (N per m, rad, m/s, rad/s).
    gain : (4, 12) the law's gain on ``[δ_1..δ_4, V_1..V_4, V_r,1..V_r,4]`` (N/m, N s/m).
    dropped_gain : (4, 2) the LQR's gain on ``(x_c, θ)`` that the law cannot apply (N/m, N/rad).
    desired_force : (4,) ``f_c`` of the last call (N, + pushes shoe and container apart).
    measured_force : (4,) the damper force the last call clipped against (N).
    """

    name = "clipped_optimal"

    def __init__(self, config=None, acc_scale: float = ACC_SCALE, force_scale: float | None = None):
        hoist = config.hoist if config is not None else HoistParams()
        period = (config.scenario if config is not None else Scenario()).control_period
        self.acc_scale = check_positive("ClippedOptimal", "acc_scale", acc_scale, "m/s^2")
        if force_scale is None:
            force_scale = default_integral_limit()
        self.force_scale = check_positive("ClippedOptimal", "force_scale", force_scale, "N")
        self.control_period = period
        self.full_gain = lqr_gain(hoist, period, self.acc_scale, self.force_scale)
        kz = self.full_gain @ pose_coordinates(hoist)
        self.dropped_gain = kz[:, :2].copy()
        k_delta, k_qd = kz[:, 2:N_Q], kz[:, N_Q:]
        self.gain = np.hstack([k_delta, k_qd @ observation_map(hoist)])
        self._neg_gain = -self.gain
        self.reset()

    def reset(self) -> None:
        self._last = [CURRENT_MIN] * N_SHOES
        self.desired_force = np.zeros(N_SHOES)
        self.measured_force = np.zeros(N_SHOES)

    def desired(self, obs: Observation) -> np.ndarray:
        """The LQR's desired damper forces ``f_c`` (N) from the observable state."""
        return self._neg_gain @ np.concatenate((obs.deflection, obs.v, obs.vr))

    def __call__(self, obs: Observation) -> np.ndarray:
        fc = self.desired(obs)
        force = mr_damper.force_scalar
        d, dr, last, fcl = obs.deflection.tolist(), obs.deflection_rate.tolist(), self._last, fc.tolist()
        fm = [force(d[i], dr[i], last[i]) for i in range(N_SHOES)]
        cur = [CURRENT_MAX if (fcl[i] - fm[i]) * fm[i] > 0.0 else CURRENT_MIN for i in range(N_SHOES)]
        self._last = cur
        self.desired_force = fc
        self.measured_force = np.array(fm)
        return np.array(cur)

    def kernel(self):
        if not self.kernel_matches(ClippedOptimal):
            return None
        from controllers.kernels import clipped_optimal as ck
        from hoist_kernels.parts import LawKernel

        return LawKernel(ck.clipped_optimal, params=ck.params(CURRENT_MAX, CURRENT_MIN, self._neg_gain),
                         state=np.full(N_SHOES, CURRENT_MIN))

    def __repr__(self) -> str:
        return (f"ClippedOptimal(acc_scale={self.acc_scale:g}, force_scale={self.force_scale:g}, "
                f"control_period={self.control_period:g})")
