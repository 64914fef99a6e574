"""What turns a controller's commands into the four shoe forces: MR dampers, no damper, an ideal actuator.

The loop (:mod:`hoist_mj.sim.loop`) is given one of these with the controller
(by default the one the controller names in ``Controller.actuator``).  Each
tick it checks the controller's four commands (:meth:`check`) and turns them
into the four forces ``f_i`` (N, ``f_i > 0`` pushes shoe ``i`` and the
container apart) at each shoe's buffer deflection and rate (:meth:`forces`).
A new kind of actuator is one class here and one line in :data:`ACTUATORS`;
its compiled form (``kernel()``, optional: without it a run uses the Python
engine) is a check and a force kernel in :mod:`hoist_mj.kernels.actuation`.
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.errors import ControllerError, ParameterError
from hoist_mj.model import mr_damper

N_SHOES = 4


def _as_commands(commands, who: str, tick: int, t: float, unit: str, meaning: str) -> np.ndarray:
    try:
        out = np.asarray(commands, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(f"controller {who!r} at tick {tick} (t = {t:.4f} s) returned "
                              f"{commands!r}: allowed four {meaning} in {unit}") from None
    if out.shape != (N_SHOES,):
        raise ControllerError(f"controller {who!r} at tick {tick} (t = {t:.4f} s) returned shape "
                              f"{out.shape}: allowed shape ({N_SHOES},), one {meaning[:-1]} in {unit} per shoe")
    return out


def _kernel_matches(obj, cls: type) -> bool:
    """Whether ``obj`` still acts as ``cls`` does (a subclass overriding ``check`` or ``forces`` does not)."""
    kind = type(obj)
    return kind.check is cls.check and kind.forces is cls.forces


class MRDampers:
    """Four MR dampers (the paper's tanh model, :mod:`hoist_mj.model.mr_damper`) driven by currents (A)."""

    name = "mr_damper"
    command = "current"
    command_unit = "A"
    #: The loop records the commands as the ``current`` signal.
    records_current = True

    def reset(self) -> None:
        """The tanh model has no internal state."""

    def check(self, commands, who: str, tick: int, t: float) -> np.ndarray:
        cur = _as_commands(commands, who, tick, t, "A", "currents")
        # Comparisons are False for NaN, so one test catches both; on Python floats (four numpy
        # reductions would cost more than the rest of the check).
        lo, hi = mr_damper.I_MIN, mr_damper.I_MAX
        c0, c1, c2, c3 = cur.tolist()
        if not (lo <= c0 <= hi and lo <= c1 <= hi and lo <= c2 <= hi and lo <= c3 <= hi):
            raise ControllerError(f"controller {who!r} at tick {tick} (t = {t:.4f} s) returned currents "
                                  f"{cur.tolist()} A: allowed finite values in [{mr_damper.I_MIN}, "
                                  f"{mr_damper.I_MAX}] A")
        return cur

    def forces(self, commands: np.ndarray, deflection: np.ndarray, deflection_rate: np.ndarray) -> np.ndarray:
        """Damper forces (N) at strokes ``deflection`` (m) and rates ``deflection_rate`` (m/s)."""
        # Python floats: numpy scalar arithmetic would cost ~10x more per damper.
        f = mr_damper.force_scalar
        d, dr, c = deflection.tolist(), deflection_rate.tolist(), commands.tolist()
        return np.array([f(d[0], dr[0], c[0]), f(d[1], dr[1], c[1]), f(d[2], dr[2], c[2]), f(d[3], dr[3], c[3])])

    def kernel(self):
        """The compiled form (an ``ActuatorKernel`` of ``hoist_mj.kernels.actuation``), or ``None`` for a
        subclass that acts otherwise."""
        if not _kernel_matches(self, MRDampers):
            return None
        from hoist_kernels.parts import ActuatorKernel
        from hoist_mj.kernels import actuation
        from hoist_mj.model.mr_damper import compiled_coefficients

        return ActuatorKernel(actuation.mr_dampers_check, actuation.mr_dampers_force, compiled_coefficients())


class NoDampers:
    """No damper fitted: no force at all, not even a damper's 0 A force; the commands are ignored."""

    name = "none"
    command = "current"
    command_unit = "A"
    records_current = False
    _ZERO = np.zeros(N_SHOES)

    def reset(self) -> None:
        """Nothing to forget."""

    def check(self, commands, who: str, tick: int, t: float) -> np.ndarray:
        return _as_commands(commands, who, tick, t, "A", "currents")

    def forces(self, commands: np.ndarray, deflection: np.ndarray, deflection_rate: np.ndarray) -> np.ndarray:
        return self._ZERO

    def kernel(self):
        """The compiled form (an ``ActuatorKernel`` of ``hoist_mj.kernels.actuation``), or ``None`` for a
        subclass that acts otherwise."""
        if not _kernel_matches(self, NoDampers):
            return None
        from hoist_kernels.parts import ActuatorKernel
        from hoist_mj.kernels import actuation

        return ActuatorKernel(actuation.accept_any, actuation.no_force, np.zeros(0))


class IdealForce:
    """An ideal force actuator in each shoe (not semi-active): the command is the force itself (N).

    The reference of what no damper law can beat; ``max_force`` (N) bounds it.
    The default 2 kN sits above the MR damper's own capacity (1.7 kN at 1 A and
    0.2 m/s), to which ``active_skyhook`` clips its forces: the bound catches a
    runaway command, it does not shape the law.
    """

    name = "ideal_force"
    command = "force"
    command_unit = "N"
    records_current = False

    def __init__(self, max_force: float = 2000.0):
        if isinstance(max_force, bool) or not isinstance(max_force, (int, float)) or not (
                math.isfinite(max_force) and max_force > 0):
            raise ParameterError(f"IdealForce.max_force = {max_force!r} N is invalid: allowed a finite number > 0")
        self.max_force = float(max_force)

    def reset(self) -> None:
        """Nothing to forget."""

    def check(self, commands, who: str, tick: int, t: float) -> np.ndarray:
        f = _as_commands(commands, who, tick, t, "N", "forces")
        if not (np.abs(f).max() <= self.max_force):
            raise ControllerError(f"controller {who!r} at tick {tick} (t = {t:.4f} s) returned forces "
                                  f"{f.tolist()} N: allowed finite values in [-{self.max_force:g}, "
                                  f"{self.max_force:g}] N")
        return f

    def forces(self, commands: np.ndarray, deflection: np.ndarray, deflection_rate: np.ndarray) -> np.ndarray:
        return commands

    def kernel(self):
        """The compiled form (an ``ActuatorKernel`` of ``hoist_mj.kernels.actuation``), or ``None`` for a
        subclass that acts otherwise."""
        if not _kernel_matches(self, IdealForce):
            return None
        from hoist_kernels.parts import ActuatorKernel
        from hoist_mj.kernels import actuation

        return ActuatorKernel(actuation.ideal_force_check, actuation.ideal_force, np.array([self.max_force]))


#: Actuator kinds by the name a controller gives in ``Controller.actuator``.
ACTUATORS = {"mr_damper": MRDampers, "none": NoDampers, "ideal_force": IdealForce}


def make_actuation(name: str):
    """A new actuator of kind ``name`` (:data:`ACTUATORS`) with its default parameters."""
    try:
        return ACTUATORS[name]()
    except (KeyError, TypeError):
        raise ParameterError(f"actuator {name!r} is invalid: allowed one of {', '.join(ACTUATORS)}") from None
