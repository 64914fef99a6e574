"""Many analytic closed-loop runs at once: the calibration's fast path.

One call steps ``B`` copies of the analytic plant (``hoist_mj.model.statespace``),
each with its own hoist parameters, through the same scenario under one
controller (``none``, ``fuzzy_skyhook`` or ``pid``), vectorized over the batch
in numpy.  Per tick it does what ``cosim.run(config, controller,
plant_kind="analytic")`` does for one plant -- read, command, damper force,
record the acceleration under that force, advance -- with the same
discretisation (``statespace.discretize``: forces zero-order hold, guide
excitation first-order hold), the same controllers (the fuzzy skyhook's own
vectorized evaluator ``FuzzySkyhook.current``; the PID's recurrences of
``controllers.pid`` written over arrays) and the same damper model
(``mr_damper.force``, ``mr_damper.inverse_current``).  The tests hold the
recorded acceleration to ``cosim.run`` on the analytic plant to 1e-9 of its
peak.  A batch of 64 costs about what 3 single runs do.

All units SI: accelerations m/s^2, velocities m/s, forces N.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.fuzzy_skyhook import FuzzySkyhook
from controllers.pid import DISCRETIZATIONS, PIDSemiActive
from hoist_mj.errors import ParameterError
from hoist_mj.model import mr_damper
from hoist_mj.model.guide import shoe_excitation, shoe_side_signs
from hoist_mj.model.params import Config, HoistParams
from hoist_mj.model.statespace import (
    N_Q,
    container_point_matrix,
    deflection_matrix,
    discretize,
    equilibrium,
    state_space,
)

CONTROLLERS = ("none", "fuzzy_skyhook", "pid")


@dataclass(frozen=True)
class BatchResult:
    """Signals of ``B`` runs, shape ``(B, n_ticks + 1)`` (``t``: ``(n_ticks + 1,)``).

    ==================  ======  ====================================================
    field               unit    meaning
    ==================  ======  ====================================================
    t                   s       sample times
    acc                 m/s^2   container lateral acceleration at the CoM (recorded
                                under the force just applied, as ``cosim.run``)
    v_c                 m/s     container lateral velocity at the CoM
    x_c                 m       container lateral displacement at the CoM
    min_roller_force    N       per run (shape ``(B,)``): least roller normal force
                                (preload included); <= 0 where a real roller lifts off
    ==================  ======  ====================================================
    """

    t: np.ndarray
    acc: np.ndarray
    v_c: np.ndarray
    x_c: np.ndarray
    min_roller_force: np.ndarray


def _stack_plants(hoists: Sequence[HoistParams], dt: float):
    mats = {k: [] for k in ("Phi", "Gu", "Gw0", "Gw1", "A6", "B6", "R6", "S", "G")}
    for h in hoists:
        A, B, R = state_space(h)
        Phi, Gu, Gw0, Gw1 = discretize(A, B, R, dt)
        for k, v in (("Phi", Phi), ("Gu", Gu), ("Gw0", Gw0), ("Gw1", Gw1), ("A6", A[N_Q]), ("B6", B[N_Q]),
                     ("R6", R[N_Q]), ("S", deflection_matrix(h)), ("G", container_point_matrix(h))):
            mats[k].append(v)
    return {k: np.stack(v) for k, v in mats.items()}


def _excitation(configs: Sequence[Config]) -> np.ndarray:
    """Guide excitation ``W`` per tick, shape ``(n_ticks + 2, B or 1, 8)`` (one shared column when all agree)."""
    scenario = configs[0].scenario
    t_all = np.arange(scenario.n_ticks + 2) * scenario.control_period

    def key(c: Config):
        return (c.hoist.l_h1, c.hoist.l_h2, c.hoist.roller_radius, c.fault, c.scenario.speed,
                c.scenario.start_height)

    cache: dict = {}
    for c in configs:
        if key(c) not in cache:
            cache[key(c)] = np.hstack(shoe_excitation(t_all, c.hoist, c.scenario))
    if len(cache) == 1:
        return next(iter(cache.values()))[:, None, :]
    return np.stack([cache[key(c)] for c in configs], axis=1)


def run_batch(configs: Config | Sequence[Config], controller: str, *, hoists: Sequence[HoistParams] | None = None,
              controller_kwargs: dict | None = None) -> BatchResult:
    """Run ``controller`` on the analytic plant of each configuration.

    Parameters
    ----------
    configs : the ``B`` configurations (hoist, fault, scenario), or one configuration
        combined with ``hoists``.  All must share the control period and the number
        of ticks; hoist, fault, speed and start height may differ.
    controller : one of :data:`CONTROLLERS`.
    hoists : with a single ``configs``: the ``B`` hoists to run on its fault and scenario.
    controller_kwargs : constructor arguments of that controller, as for
        ``controllers.make`` (fuzzy gains; PID gains, ``filter_coefficient``,
        ``discretization``, ``integral_limit``).

    Raises ``ParameterError`` (a ``ValueError``) for an unknown controller, an empty batch, configurations
    of different lengths or periods, or bad controller arguments (the controller's
    own checks), and ``FloatingPointError`` if a run diverges.
    """
    if controller not in CONTROLLERS:
        raise ParameterError(f"controller = {controller!r} is invalid: allowed one of {', '.join(CONTROLLERS)}")
    if isinstance(configs, Config):
        configs = [configs] if hoists is None else [configs._replace(hoist=h) for h in hoists]
    elif hoists is not None:
        raise ParameterError("hoists is only allowed with a single Config")
    configs = list(configs)
    if not configs:
        raise ParameterError("configs is empty: allowed one or more configurations")
    scenario = configs[0].scenario
    for c in configs[1:]:
        if (c.scenario.n_ticks, c.scenario.control_period) != (scenario.n_ticks, scenario.control_period):
            raise ParameterError(f"scenario.duration / control_period = {c.scenario.duration} s / "
                             f"{c.scenario.control_period} s is invalid: allowed the batch's "
                             f"{scenario.duration} s / {scenario.control_period} s for every member")
    hoists = [c.hoist for c in configs]
    kwargs = dict(controller_kwargs or {})
    n = scenario.n_ticks + 1
    dt = scenario.control_period
    nb = len(hoists)
    P = _stack_plants(hoists, dt)
    W = _excitation(configs)
    side = shoe_side_signs()
    preload = np.array([h.preload for h in hoists])[:, None]
    k_r = np.array([h.k_r for h in hoists])[:, None]
    c_r = np.array([h.c_r for h in hoists])[:, None]

    fuzzy = pid = None
    if controller == "fuzzy_skyhook":
        fuzzy = FuzzySkyhook(**kwargs)
    elif controller == "pid":
        pid = PIDSemiActive(configs[0], **kwargs)  # validates the arguments; its constants drive the arrays below
        if pid.discretization not in DISCRETIZATIONS:  # pragma: no cover - checked by PIDSemiActive
            raise ParameterError(pid.discretization)
        z = np.zeros(nb)
        filt = np.zeros(nb)
        prev_e = None
        z_max = pid.integral_limit / pid.ki if pid.ki > 0 else np.inf

    # The same products, in the same order, as AnalyticPlant.advance / .acceleration.
    Phi, Gu, Gw0, Gw1 = P["Phi"], P["Gu"], P["Gw0"], P["Gw1"]
    A6, B6, R6, S = P["A6"], P["B6"], P["R6"], P["S"]
    SG = np.concatenate([S, P["G"]], axis=1)  # (B, 8, 6): deflection rates and container velocities at the shoes
    x = np.zeros((nb, 12))
    W0 = np.broadcast_to(W[0], (nb, 8))
    for b in np.nonzero(np.any(W0 != 0.0, axis=1))[0]:  # at rest on faces already under a roller
        x[b] = equilibrium(hoists[b], W0[b, :4], W0[b, 4:])
    u = np.zeros((nb, 4))
    acc = np.empty((nb, n))
    v_c = np.empty((nb, n))
    x_c = np.empty((nb, n))
    min_rf = np.full(nb, np.inf)
    ein = np.einsum
    for k in range(n):
        w = W[k]
        q, qd = x[:, :N_Q], x[:, N_Q:]
        shoe_x, shoe_v = q[:, 2:], qd[:, 2:]
        roller_force = preload + side * (k_r * (w[:, :4] - shoe_x) + c_r * (w[:, 4:] - shoe_v))
        np.minimum(min_rf, roller_force.min(axis=1), out=min_rf)
        x_c[:, k] = q[:, 0]
        v_c[:, k] = qd[:, 0]
        if controller != "none":
            delta = ein("bij,bj->bi", S, q)
            sg = ein("bij,bj->bi", SG, qd)
            ddelta, v = sg[:, :4], sg[:, 4:]
            if fuzzy is not None:
                current = fuzzy.current(v, v - shoe_v)
            else:
                # The acceleration the sensor gives: under the forces of the period ending now.
                e = ein("bj,bj->b", A6, x) + ein("bj,bj->b", B6, u) + ein("bj,bj->b", R6, w)
                current = _pid_current(pid, e, z, filt, prev_e, z_max, delta, ddelta)
                prev_e = e
            u = mr_damper.force(delta, ddelta, current)
        acc[:, k] = ein("bj,bj->b", A6, x) + ein("bj,bj->b", B6, u) + ein("bj,bj->b", R6, w)
        if k < n - 1:
            x = (ein("bij,bj->bi", Phi, x) + ein("bij,bj->bi", Gu, u)
                 + ein("bij,bj->bi", Gw0, w) + ein("bij,bj->bi", Gw1, W[k + 1]))
            if not np.all(np.isfinite(x)):
                raise FloatingPointError(f"batch analytic model diverged at t = {(k + 1) * dt:.4f} s")
    return BatchResult(np.arange(n) * dt, acc, v_c, x_c, min_rf)


def _pid_current(pid: PIDSemiActive, e, z, filt, prev_e, z_max, delta, ddelta):
    """One PID tick over the batch, updating ``z`` and ``filt`` in place (see ``controllers.pid``)."""
    T, N = pid.control_period, pid.filter_coefficient
    backward = pid.discretization == "backward_euler"
    if backward:
        np.clip(z + e * T, -z_max, z_max, out=z)
    z_now = z.copy()
    if N is None:
        de = np.zeros_like(e) if prev_e is None else (e - prev_e) / T
    elif backward:
        filt[:] = (filt + N * T * e) / (1.0 + N * T)
        de = N * (e - filt)
    else:
        de = N * (e - filt)
        filt[:] = pid._pole * filt + (1.0 - pid._pole) * e
    if not backward:
        np.clip(z + e * T, -z_max, z_max, out=z)
    u = -(pid.kp * e + pid.ki * z_now + pid.kd * de)
    return mr_damper.inverse_current(pid.side_sign[None, :] * u[:, None], delta, ddelta)
