"""What every plant (analytic model, MuJoCo prototype) offers the control loop, and the one recording loop.

A plant owns its state and advances by one control period at a time; the
loop (:mod:`hoist_mj.sim.loop`) owns time and asks the plant for named
read-outs, then sets the four shoe forces (N; ``f_i > 0`` pushes shoe ``i`` and
the container apart, docs/paper.md §2) before the next period.  Every signal
name means the same on every plant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hoist_mj.errors import SimulationError
from hoist_mj.model.guide import shoe_excitation
from hoist_mj.model.params import Config
from hoist_mj.sim.events import Events


@dataclass(frozen=True)
class PlantReadings:
    """One sample of the plant, SI units.

    ============================  =====  ===========================================
    field                         unit   meaning
    ============================  =====  ===========================================
    t                             s      time
    x_c                           m      container lateral displacement at the CoM
    theta                         rad    container pitch
    v_c                           m/s    lateral velocity at the CoM
    omega                         rad/s  pitch rate
    acc                           m/s^2  lateral acceleration at the CoM
    shoe_x (4)                    m      shoe lateral positions from rest
    shoe_v (4)                    m/s    shoe lateral velocities
    deflection (4)                m      buffer deflection delta_i, + in compression
    deflection_rate (4)           m/s    d(delta_i)/dt
    container_v_at_shoe (4)       m/s    container lateral velocity at shoe i
    roller_force (4)              N      the guide's normal force on roller i (incl. preload)
    tyre_force (4)                N      the roller tyre's force on shoe i (incl. preload)
    drive_force                   N      vertical force of the hoist drive on the carrier
    ============================  =====  ===========================================

    The analytic model's roller is massless (its tyre is the spring ``k_r``,
    ``c_r``), so there ``tyre_force`` equals ``roller_force``; it has no
    vertical dynamics, so its ``drive_force`` is 0.  On the prototype the
    roller's rim has a mass: the contact force and the tyre force differ by
    the rim's inertia.
    """

    t: float
    x_c: float
    theta: float
    v_c: float
    omega: float
    acc: float
    shoe_x: np.ndarray
    shoe_v: np.ndarray
    deflection: np.ndarray
    deflection_rate: np.ndarray
    container_v_at_shoe: np.ndarray
    roller_force: np.ndarray
    tyre_force: np.ndarray
    drive_force: float


#: Units of the recorded signals (PlantReadings fields, plus the loop's own).
SIGNAL_UNITS = {
    "t": "s",
    "x_c": "m",
    "theta": "rad",
    "v_c": "m/s",
    "omega": "rad/s",
    "acc": "m/s^2",
    "shoe_x": "m",
    "shoe_v": "m/s",
    "deflection": "m",
    "deflection_rate": "m/s",
    "container_v_at_shoe": "m/s",
    "roller_force": "N",
    "tyre_force": "N",
    "drive_force": "N",
    "current": "A",
    "damper_force": "N",
    "guide_x": "m",
}


class Plant(Protocol):
    """The stepping interface shared by the analytic model and the prototype.

    A plant may also offer ``compiled()``: its closed loop for the compiled
    engine (``hoist_mj.sim.compiled``), or ``None``; a plant without it runs on
    the Python engine (``docs/compiled.md``).
    """

    config: Config

    def reset(self) -> None:
        """Return to the rest state at t = 0."""

    def read(self) -> PlantReadings:
        """Read-outs at the present time."""

    def set_damper_forces(self, forces: np.ndarray) -> None:
        """Damper forces (N, shape (4,)) held over the next control period."""

    def advance(self) -> None:
        """Advance one control period."""

    def acceleration(self) -> float:
        """Container lateral acceleration at the CoM (m/s^2) now, under the forces last set.

        ``read().acc`` before setting the forces is what a sensor gives the
        controller; this, after setting them, is what the run records.
        """

    def roller_force(self) -> np.ndarray:
        """The guide's normal force on each roller (N, (4,)) now, under the forces last set: what the run records.

        On the prototype the contact force answers the damper forces at once
        (by ~0.05 N at a 1 A switch); on the analytic model it does not.
        """

    def guide_excitation(self) -> np.ndarray:
        """Guide-face displacement seen by each roller now (m, lab x)."""

    def events(self, signals: dict) -> Events:
        """What happened in a run with these recorded signals (contact losses, end stops, runaway)."""


#: PlantReadings fields recorded every tick (``acc`` and ``roller_force`` are
#: recorded separately, under the force just applied; ``t`` follows from the tick).
RECORDED_READINGS = ("x_c", "theta", "v_c", "omega", "shoe_x", "shoe_v", "deflection", "deflection_rate",
                     "container_v_at_shoe", "tyre_force", "drive_force")


def advance_failure(plant: Plant, label: str, tick: int, dt: float, exc: Exception) -> SimulationError:
    """The error for ``plant`` failing while advancing to ``tick`` (every recording loop raises this one)."""
    return SimulationError(f"{type(plant).__name__}{' ' + label if label else ''} failed at tick "
                           f"{tick} (t = {tick * dt:.4f} s): {exc}")


def record_run(plant: Plant, config: Config, forces_for: Callable[[int, PlantReadings], np.ndarray], *,
               label: str = "", observer: Callable[[int, Plant], None] | None = None,
               progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
    """Step ``plant`` over the scenario and record every tick (the one recording loop:
    the co-simulation and each plant's open-loop ``simulate`` use it).

    Each tick ``k``: read the plant, ask ``forces_for(k, readings)`` for the
    four damper forces (N), set them, record the readings, and the acceleration
    and the roller forces under those forces (``Plant.acceleration``,
    ``Plant.roller_force``), call ``observer(k, plant)``,
    advance.  ``progress(k, n_ticks)`` is called every 100 ticks.  A plant
    that fails while advancing raises :class:`hoist_mj.errors.SimulationError`
    naming the plant, ``label`` and the tick.

    Returns the signals (``SIGNAL_UNITS``) with ``damper_force`` and
    ``guide_x``; the plant is reset first.
    """
    plant.reset()
    n = config.scenario.n_ticks + 1
    dt = config.scenario.control_period
    rec = {name: np.empty((n,)) for name in ("x_c", "theta", "v_c", "omega", "acc", "drive_force")}
    for name in ("shoe_x", "shoe_v", "deflection", "deflection_rate", "container_v_at_shoe", "roller_force",
                 "tyre_force", "damper_force"):
        rec[name] = np.empty((n, 4))
    acc, roller_force, damper_force = rec["acc"], rec["roller_force"], rec["damper_force"]
    readings = [(name, rec[name]) for name in RECORDED_READINGS]
    for k in range(n):
        r = plant.read()
        force = forces_for(k, r)
        plant.set_damper_forces(force)
        for name, signal in readings:
            signal[k] = getattr(r, name)
        # The acceleration (and the prototype's contact force) have a feedthrough from
        # the force just set: record them under that force (whoever chose the force
        # saw the acceleration under the previous one).
        acc[k] = plant.acceleration()
        roller_force[k] = plant.roller_force()
        damper_force[k] = force
        if observer is not None:
            observer(k, plant)
        if k < n - 1:
            try:
                plant.advance()
            except (FloatingPointError, RuntimeError) as exc:
                raise advance_failure(plant, label, k + 1, dt, exc) from exc
        if progress is not None and k % 100 == 0:
            progress(k, n - 1)
    rec["t"] = np.arange(n) * dt
    # The guide excitation is known in advance: sampled once, not per tick.
    rec["guide_x"] = shoe_excitation(rec["t"], config.hoist, config.scenario)[0]
    return rec


def open_loop(plant: Plant, config: Config, damper_forces: Callable[[PlantReadings], np.ndarray] | None = None,
              label: str = "") -> dict[str, np.ndarray]:
    """Record a run of ``plant`` with forces from ``damper_forces(readings)`` (N, (4,)) each tick, or none.

    What each plant's own ``simulate`` runs (no controller, no actuation).
    """
    zero = np.zeros(4)
    if damper_forces is None:
        def forces_for(k, r):
            return zero
    else:
        def forces_for(k, r):
            return np.asarray(damper_forces(r), dtype=float).reshape(4)
    return record_run(plant, config, forces_for, label=label)
