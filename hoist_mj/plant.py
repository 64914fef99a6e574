"""What every plant (analytic model, MuJoCo prototype) offers the control loop.

A plant owns its state and advances by one control period at a time; the
loop (``hoist_mj.cosim``) owns time and asks the plant for named read-outs,
then sets the four damper forces (N, ``f_i > 0`` pushes shoe ``i`` and the
container apart, paper-notes §2) before the next period.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .params import Config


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
    roller_force (4)              N      roller normal contact force (incl. preload)
    ============================  =====  ===========================================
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
    "current": "A",
    "damper_force": "N",
    "guide_x": "m",
}


class Plant(Protocol):
    """The stepping interface shared by the analytic model and the prototype."""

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

    def guide_excitation(self) -> np.ndarray:
        """Guide-face displacement seen by each roller now (m, lab x)."""

    def events(self, signals: dict) -> dict:
        """What happened in a run with these recorded signals (contact losses, ...), JSON-able."""
