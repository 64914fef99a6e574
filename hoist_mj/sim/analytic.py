"""The paper's linear model as a plant the control loop can step (exact ZOH/FOH discretisation)."""

from __future__ import annotations

import numpy as np

from hoist_mj.model.guide import shoe_excitation, shoe_side_signs
from hoist_mj.model.params import Config
from hoist_mj.model.statespace import (
    N_Q,
    N_X,
    container_point_matrix,
    deflection_matrix,
    discretize,
    equilibrium,
    state_space,
)
from hoist_mj.sim.events import Events, detect_events
from hoist_mj.sim.plant import SIGNAL_UNITS, PlantReadings, open_loop
from hoist_mj.sim.signals import SimResult


class AnalyticPlant:
    """The linear model as a plant the control loop can step (see ``plant.Plant``)."""

    def __init__(self, config: Config):
        self.config = config
        hoist, _, scenario = config
        self.A, self.B, self.R = state_space(hoist)
        self.dt = scenario.control_period
        self.Phi, self.Gu, self.Gw0, self.Gw1 = discretize(self.A, self.B, self.R, self.dt)
        self.S = deflection_matrix(hoist)
        self.G = container_point_matrix(hoist)
        self.side_sign = shoe_side_signs()
        # The excitation is known in advance: sample it once for the whole run.
        t_all = np.arange(scenario.n_ticks + 2) * self.dt
        x_r, xd_r = shoe_excitation(t_all, hoist, scenario)
        self._W_all = np.hstack([x_r, xd_r])
        self.reset()

    def reset(self) -> None:
        self.k = 0
        self.u = np.zeros(4)
        self._w = self._excitation(0)
        # At rest on the faces under the rollers at t = 0 (zero on an undisturbed guide).
        self.x = equilibrium(self.config.hoist, self._w[:4], self._w[4:]) if np.any(self._w) else np.zeros(N_X)

    @property
    def time(self) -> float:
        return self.k * self.dt

    def _excitation(self, k: int) -> np.ndarray:
        if k < len(self._W_all):
            return self._W_all[k]
        x_r, xd_r = shoe_excitation(np.array([k * self.dt]), self.config.hoist, self.config.scenario)
        return np.concatenate([x_r[0], xd_r[0]])

    def guide_excitation(self) -> np.ndarray:
        return self._w[:4].copy()

    def set_damper_forces(self, forces: np.ndarray) -> None:
        self.u = np.asarray(forces, dtype=float).reshape(4)

    def advance(self) -> None:
        w_next = self._excitation(self.k + 1)
        self.x = self.Phi @ self.x + self.Gu @ self.u + self.Gw0 @ self._w + self.Gw1 @ w_next
        self._w = w_next
        self.k += 1
        if not np.all(np.isfinite(self.x)):
            raise FloatingPointError(f"analytic model diverged at t = {self.time:.4f} s (non-finite state)")

    def acceleration(self) -> float:
        """Container lateral acceleration at the CoM (m/s^2) now, under the forces last set."""
        # The same products as read(), so the two agree to the last bit.
        return float((self.A @ self.x + self.B @ self.u + self.R @ self._w)[N_Q])

    def roller_force(self) -> np.ndarray:
        """The guide's normal force on each roller (N, (4,)) now: the tyre spring's, no feedthrough from the forces."""
        hoist = self.config.hoist
        q, qd = self.x[:N_Q], self.x[N_Q:]
        r, rd = self._w[:4], self._w[4:]
        # The same products as read(), so the two agree to the last bit.
        return hoist.preload + self.side_sign * (hoist.k_r * (r - q[2:]) + hoist.c_r * (rd - qd[2:]))

    def events(self, signals: dict) -> Events:
        """Events of a run (``hoist_mj.sim.events``); a contact loss here is the bilateral
        roller spring in tension, where a real roller would lift off."""
        return detect_events(signals, self.config)

    def read(self) -> PlantReadings:
        hoist = self.config.hoist
        q, qd = self.x[:N_Q], self.x[N_Q:]
        xdot = self.A @ self.x + self.B @ self.u + self.R @ self._w
        shoe_x, shoe_v = q[2:], qd[2:]
        r, rd = self._w[:4], self._w[4:]
        guide_push = hoist.k_r * (r - shoe_x) + hoist.c_r * (rd - shoe_v)
        roller = hoist.preload + self.side_sign * guide_push
        return PlantReadings(
            t=self.time,
            x_c=float(q[0]), theta=float(q[1]), v_c=float(qd[0]), omega=float(qd[1]),
            acc=float(xdot[N_Q]),
            shoe_x=shoe_x.copy(), shoe_v=shoe_v.copy(),
            deflection=self.S @ q, deflection_rate=self.S @ qd,
            container_v_at_shoe=self.G @ qd,
            roller_force=roller, tyre_force=roller.copy(), drive_force=0.0,
        )


def simulate(config: Config, damper_forces=None) -> SimResult:
    """Run the analytic model over the scenario.

    Parameters
    ----------
    config : hoist, fault and scenario.
    damper_forces : optional callback ``(readings: PlantReadings) -> forces (N, (4,))``
        called once per control period; ``None`` means no damper force.

    Returns
    -------
    SimResult with the signals of ``hoist_mj.sim.plant.SIGNAL_UNITS`` sampled every
    control period; ``meta["events"]`` as the loop reports them.
    """
    plant = AnalyticPlant(config)
    signals = open_loop(plant, config, damper_forces, label="(analytic model)")
    meta = {"model": "analytic", "events": plant.events(signals).as_dict()}
    return SimResult(signals, {k: SIGNAL_UNITS[k] for k in signals}, meta)
