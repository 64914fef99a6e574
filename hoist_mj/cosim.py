"""The co-simulation loop: any plant, any controller, one tick at a time.

This replaces the paper's Adams/Simulink co-simulation.  Each control tick:

1. read the plant (``plant.Plant.read``) and build the controller's
   :class:`controllers.Observation`;
2. ask the controller for the four damper currents (A) and check them;
3. turn each current into a damper force with the tanh model at that
   damper's stroke and stroke rate (its buffer deflection delta_i and rate);
4. apply the forces and advance the plant one control period (an integer
   number of physics substeps, fixed by ``Scenario``).

The controller sees the acceleration at t_k under the forces of the period
that ends there (what an accelerometer gives it before the new command); the
recorded acceleration at tick k is the one under the forces just applied, as
``statespace.simulate`` and ``prototype.simulate`` record it.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from controllers import Controller, Observation
from controllers import make as make_controller

from . import mr_damper
from .guide import shoe_excitation
from .errors import ControllerError, SimulationError
from .params import Config
from .plant import SIGNAL_UNITS
from .signals import SimResult

PLANTS = ("prototype", "analytic")
_force = mr_damper.force_scalar

_READING_FIELDS = ("x_c", "theta", "v_c", "omega", "shoe_x", "shoe_v", "deflection", "deflection_rate",
                   "container_v_at_shoe", "roller_force")


def make_plant(config: Config, kind: str = "prototype"):
    """The MuJoCo prototype or the analytic model, both behind ``plant.Plant``."""
    if kind == "prototype":
        from .prototype import Prototype
        return Prototype(config)
    if kind == "analytic":
        from .statespace import AnalyticPlant
        return AnalyticPlant(config)
    raise ValueError(f"plant = {kind!r} is invalid: allowed one of {PLANTS}")


def _check_currents(currents, controller: Controller, tick: int, t: float) -> np.ndarray:
    try:
        cur = np.asarray(currents, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(f"controller {controller.name!r} at tick {tick} (t = {t:.4f} s) returned "
                              f"{currents!r}: allowed four currents in A") from None
    if cur.shape != (4,):
        raise ControllerError(f"controller {controller.name!r} at tick {tick} (t = {t:.4f} s) returned shape "
                              f"{cur.shape}: allowed shape (4,), one current in A per damper")
    # min/max comparisons are False for NaN, so one test catches both.
    if not (cur.min() >= mr_damper.I_MIN and cur.max() <= mr_damper.I_MAX):
        raise ControllerError(f"controller {controller.name!r} at tick {tick} (t = {t:.4f} s) returned currents "
                              f"{cur.tolist()} A: allowed finite values in [{mr_damper.I_MIN}, {mr_damper.I_MAX}] A")
    return cur


def run(config: Config, controller: Controller | str, plant=None, *, plant_kind: str = "prototype",
        progress: Callable[[int, int], None] | None = None,
        observer: Callable[[int, object], None] | None = None) -> SimResult:
    """Run one controller on one scenario and record every signal.

    Parameters
    ----------
    config : hoist, fault, scenario.
    controller : a :class:`controllers.Controller` or a registry name (``controllers.NAMES``).
    plant : an existing plant to reuse (it is reset); else one of ``plant_kind`` is built.
    progress : optional ``callback(tick, n_ticks)``, called every 100 ticks.
    observer : optional ``callback(tick, plant)`` at every tick, after the forces
        are set and before the plant advances (e.g. to keep joint positions for
        an animation).

    Returns
    -------
    SimResult with the signals of ``plant.SIGNAL_UNITS`` (per tick) and meta
    (controller, plant, wall time, events reported by the plant).
    """
    if isinstance(controller, str):
        controller = make_controller(controller, config)
    if plant is None:
        plant = make_plant(config, plant_kind)
    plant.reset()
    controller.reset()
    n = config.scenario.n_ticks + 1
    rec = {name: np.empty((n,)) for name in ("t", "x_c", "theta", "v_c", "omega", "acc")}
    for name in ("shoe_x", "shoe_v", "deflection", "deflection_rate", "container_v_at_shoe", "roller_force",
                 "current", "damper_force"):
        rec[name] = np.empty((n, 4))
    fitted = controller.damper_fitted
    zero = np.zeros(4)
    wall0 = time.perf_counter()
    for k in range(n):
        r = plant.read()
        obs = Observation.from_readings(r)
        cur = _check_currents(controller(obs), controller, k, r.t)
        if fitted:
            # Python floats: numpy scalar arithmetic would cost ~10x more per damper.
            d, dr, c = r.deflection.tolist(), r.deflection_rate.tolist(), cur.tolist()
            force = np.array([_force(d[0], dr[0], c[0]), _force(d[1], dr[1], c[1]),
                              _force(d[2], dr[2], c[2]), _force(d[3], dr[3], c[3])])
        else:
            force = zero
        plant.set_damper_forces(force)
        rec["t"][k] = r.t
        for name in _READING_FIELDS:
            rec[name][k] = getattr(r, name)
        # The acceleration has a feedthrough from the force just set: record it
        # under that force (the controller saw it under the previous one).
        rec["acc"][k] = plant.acceleration()
        rec["current"][k] = cur if fitted else zero
        rec["damper_force"][k] = force
        if observer is not None:
            observer(k, plant)
        if k < n - 1:
            try:
                plant.advance()
            except (FloatingPointError, RuntimeError) as exc:
                raise SimulationError(f"{type(plant).__name__} with controller {controller.name!r} failed at "
                                      f"tick {k + 1} (t = {r.t + config.scenario.control_period:.4f} s): {exc}") from exc
        if progress is not None and k % 100 == 0:
            progress(k, n - 1)
    wall = time.perf_counter() - wall0
    # The guide excitation is known in advance: sample it once, not per tick.
    rec["guide_x"] = shoe_excitation(rec["t"], config.hoist, config.scenario)[0]
    meta = {"controller": controller.name, "plant": type(plant).__name__, "wall_time_s": wall,
            "ticks": n - 1, "control_period_s": config.scenario.control_period,
            "physics_substeps": config.scenario.substeps}
    if hasattr(plant, "events"):
        meta["events"] = plant.events(rec)
    return SimResult(rec, {k: SIGNAL_UNITS[k] for k in rec}, meta)
