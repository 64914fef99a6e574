"""The paper's linear model as a plant the control loop can step (exact ZOH/FOH discretisation)."""

from __future__ import annotations

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.interrupts import raise_if_noted
from hoist_mj.model.guide import sampled_excitation, shoe_excitation, shoe_side_signs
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
from hoist_mj.sim.compiled import CommandTicks
from hoist_mj.sim.events import Events, detect_events
from hoist_mj.sim.plant import SIGNAL_UNITS, PlantReadings, advance_failure, open_loop
from hoist_mj.sim.signals import SimResult


class AnalyticPlant:
    """The linear model as a plant the control loop can step (see ``plant.Plant``).

    ``excitation``: the run's sampled guide excitation
    (:func:`hoist_mj.model.guide.sampled_excitation` of this config), when the
    caller already has it for another config with the same
    :func:`~hoist_mj.model.guide.excitation_key` (the batch runs); by default
    it is sampled here.
    """

    def __init__(self, config: Config, excitation: np.ndarray | None = None):
        self.config = config
        hoist, _, scenario = config
        self.A, self.B, self.R = state_space(hoist)
        self.dt = scenario.control_period
        self.Phi, self.Gu, self.Gw0, self.Gw1 = discretize(self.A, self.B, self.R, self.dt)
        self.S = deflection_matrix(hoist)
        self.G = container_point_matrix(hoist)
        self.side_sign = shoe_side_signs()
        # The excitation is known in advance: sample it once for the whole run.
        if excitation is None:
            excitation = sampled_excitation(hoist, scenario)
        elif np.shape(excitation) != (scenario.n_ticks + 2, 8):
            raise ParameterError(f"AnalyticPlant: excitation of shape {np.shape(excitation)}: allowed "
                                 f"({scenario.n_ticks + 2}, 8), the sampled excitation of this config")
        self._W_all = np.array(excitation, dtype=float)  # a copy: the caller's array may be shared
        self._compiled_inputs = None  # the compiled loop's arrays, built on its first run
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

    def compiled(self) -> _CompiledAnalytic | None:
        """This plant's compiled form: its closed loop for the compiled engine (``hoist_mj.sim.compiled``);
        ``None`` for a subclass that steps or reads differently (it runs on the Python engine)."""
        kind = type(self)
        if any(getattr(kind, name) is not getattr(AnalyticPlant, name) for name in _STEPPING):
            return None
        return _CompiledAnalytic(self)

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


#: The methods the compiled loop stands in for: a subclass overriding one runs on the Python engine.
_STEPPING = ("reset", "read", "set_damper_forces", "advance", "acceleration", "roller_force")
_PROGRESS_EVERY = 100
#: Ticks per compiled call at most: Ctrl-C is seen between calls (~10 ms of ticks here).
_CHUNK_TICKS = 20_000


class _CompiledAnalytic:
    """An :class:`AnalyticPlant`'s closed loop on the compiled engine (:mod:`hoist_mj.kernels.analytic_loop`)."""

    def __init__(self, plant: AnalyticPlant):
        self.plant = plant

    def _inputs(self, n: int) -> dict:
        # The matrices and the excitation's terms depend on the plant alone: built once per plant.
        plant = self.plant
        if plant._compiled_inputs is None:
            from hoist_mj.kernels import analytic_loop as al

            c = np.ascontiguousarray
            A, B, S, G = (c(a, dtype=np.float64) for a in (plant.A, plant.B, plant.S, plant.G))
            MT = c(np.hstack([plant.Phi, plant.Gu]).T, dtype=np.float64)
            W = c(plant._W_all[:n], dtype=np.float64)
            E, r_acc = np.zeros((n, MT.shape[1])), np.zeros(n)
            al.excitation_terms(c(plant.Gw0, dtype=np.float64), c(plant.Gw1, dtype=np.float64),
                                c(plant.R[S.shape[1]], dtype=np.float64), W, E, r_acc)
            h = plant.config.hoist
            plant._compiled_inputs = {"A": A, "B": B, "MT": MT, "S": S, "G": G, "W": W, "E": E, "r_acc": r_acc,
                                      "side": c(plant.side_sign, dtype=np.float64),
                                      "dt_preload_kr_cr": np.array([plant.dt, h.preload, h.k_r, h.c_r])}
        return plant._compiled_inputs

    def command_ticks(self, chain, monitor, out_size: int) -> _AnalyticTicks:
        """The run one tick per call, the commands from outside (:class:`hoist_mj.sim.compiled.CommandTicks`)."""
        return _AnalyticTicks(self, chain, monitor, out_size)

    def run(self, chain, *, label: str, progress=None, refused=None) -> dict[str, np.ndarray]:
        """The recorded signals of one run with the compiled control ``chain`` (``hoist_kernels.chain.Chain``),
        the commands under ``"command"``; ``refused(command, tick)`` raises for commands the actuator refused."""
        from hoist_kernels.chain import W_COMMAND
        from hoist_mj.kernels import analytic_loop as al

        plant = self.plant
        plant.reset()
        n = plant.config.scenario.n_ticks + 1
        dt = plant.dt
        p = self._inputs(n)
        chain_iw, chain_w = chain.pack()
        n_x = len(plant.x)
        z = np.zeros(p["MT"].shape[0])
        z[:n_x], z[n_x:n_x + 4] = plant.x, plant.u
        # Every entry is written (a failed run raises), so no zero-filling of ~2 MB per run.
        scalars = np.empty((len(al.SCALARS), n))
        per_shoe = np.empty((len(al.PER_SHOE), n, 4))
        stop = np.zeros(2, dtype=np.int64)
        step = _CHUNK_TICKS if progress is None else _PROGRESS_EVERY
        for k0 in range(0, n, step):
            k1 = min(k0 + step, n)
            al.run_ticks(k0, k1, p["A"], p["B"], p["MT"], p["S"], p["G"], p["W"], p["E"], p["r_acc"], p["side"],
                         chain_iw, chain_w, z, p["dt_preload_kr_cr"], scalars, per_shoe, stop)
            raise_if_noted()  # a Ctrl-C some destructor swallowed (hoist_mj/interrupts.py)
            if stop[0] == 1:
                k = int(stop[1])
                refused(chain_w[W_COMMAND:W_COMMAND + 4].copy(), k)
                raise AssertionError(f"the compiled chain refused commands at tick {k} that the actuator accepts")
            if stop[0] == 2:
                k = int(stop[1])
                plant.k, plant.x = k, z[:n_x].copy()
                exc = FloatingPointError(f"analytic model diverged at t = {plant.time:.4f} s (non-finite state)")
                raise advance_failure(plant, label, k, dt, exc) from exc
            if progress is not None:
                for k in range(k0, k1, _PROGRESS_EVERY):
                    progress(k, n - 1)
        plant.k, plant.x, plant.u = n - 1, z[:n_x].copy(), z[n_x:n_x + 4].copy()
        plant._w = plant._excitation(n - 1)
        out = dict(zip(al.SCALARS, scalars))
        out.update(zip(al.PER_SHOE, per_shoe))
        out["tyre_force"] = out["roller_force"].copy()  # the massless roller: the tyre's force is the guide's
        out["drive_force"] = np.zeros(n)
        out["guide_x"] = p["W"][:, :4].copy()  # the excitation already sampled at every tick
        return out


class _AnalyticTicks(CommandTicks):
    """An :class:`AnalyticPlant` stepped one tick per call by :func:`hoist_mj.kernels.analytic_loop.command_tick`.

    :meth:`step` (the tick, its four commands: float64, contiguous) returns ``0`` (advanced, the next
    observation in ``seen``), ``1`` (the actuator refused the commands: nothing changed),
    :data:`hoist_kernels.tick.STOPPED` or :data:`hoist_kernels.tick.LAST` (not advanced), and raises the
    plant's own ``FloatingPointError`` when the state becomes non-finite (as ``AnalyticPlant.advance``).
    """

    def __init__(self, form: _CompiledAnalytic, chain, monitor, out_size: int):
        super().__init__(chain, monitor, out_size)
        from hoist_mj.kernels import analytic_loop as al

        self.plant = plant = form.plant
        self._al = al
        self._command_tick = al.command_tick
        n = plant.config.scenario.n_ticks + 1
        p = form._inputs(n)
        self.z = np.zeros(p["MT"].shape[0])
        self._n_x = len(plant.x)
        self._scratch = (np.zeros(self._n_x), np.zeros(5))
        self.t = al.table(p["A"], p["B"], p["MT"], p["S"], p["G"], p["W"], p["E"], p["r_acc"], p["side"],
                          p["dt_preload_kr_cr"], self.z, *self._scratch, last=n - 1)
        self._inputs = p  # kept alive: the table holds their addresses

    def reset(self) -> None:
        """The plant at rest, the stages at their reset state, tick 0 observed."""
        plant = self.plant
        plant.reset()
        self._reset_states()
        n_x = self._n_x
        self.z[:n_x], self.z[n_x:n_x + 4] = plant.x, plant.u
        self._al.observe_tick(0, self.t, self.x)

    def step(self, k: int, commands: np.ndarray) -> int:
        status = self._command_tick(k, self.t, self.x, commands)
        if status != 2:  # al.DIVERGED
            return status
        plant = self.plant
        plant.k, plant.x = k + 1, self.z[:self._n_x].copy()
        raise FloatingPointError(f"analytic model diverged at t = {plant.time:.4f} s (non-finite state)")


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
