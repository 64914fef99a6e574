"""The co-simulation loop: any plant, any controller, any actuation, one tick at a time.

This replaces the paper's Adams/Simulink co-simulation.  Each control tick:

1. read the plant (``Plant.read``) and build the controller's
   :class:`controllers.Observation`;
2. ask the controller for its four commands and let the actuation check them
   (currents in [0, 1] A for MR dampers);
3. let the actuation turn them into forces (the tanh damper model at each
   damper's stroke and stroke rate, its buffer deflection delta_i and rate);
4. apply the forces and advance the plant one control period (an integer
   number of physics substeps, fixed by ``Scenario``).

The controller sees the acceleration at t_k under the forces of the period
that ends there (what an accelerometer gives it before the new command); the
recorded acceleration (and the prototype's roller contact force) at tick k is
the one under the forces just applied.

Two engines run that loop.  ``engine="python"`` calls the plant, the
controller and the actuation through their Python methods every tick (any
user-written :class:`controllers.Controller` runs this way).  ``"auto"`` (the
default) runs the per-tick work compiled (:mod:`hoist_mj.sim.compiled`) when
every part of the run offers a compiled form (the plant, the controller, the
actuation, and the scenario's damper lag and sensor chain when they are not
ideal), and falls back to the Python engine otherwise; the two record the same
signals (held equal to 1e-9 by the tests, on the prototype to the last bit)
and fail with the same messages.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from controllers import Controller, Observation
from controllers import make as make_controller
from hoist_mj.errors import ParameterError
from hoist_mj.model.damper_dynamics import DamperLag
from hoist_mj.model.params import Config
from hoist_mj.model.sensors import Sensors
from hoist_mj.sim.actuation import make_actuation
from hoist_mj.sim.plant import SIGNAL_UNITS, record_run
from hoist_mj.sim.plants import make_plant
from hoist_mj.sim.signals import SimResult

#: Names of the loop's engines (see the module docstring).
ENGINES = ("auto", "python")


def _shown(value) -> str:
    text = repr(value)
    return f"{text[:60]}... ({type(value).__name__})" if len(text) > 60 else f"{text} ({type(value).__name__})"


def _as_config(config) -> Config:
    """``config`` as a :class:`Config`: one already, or a dict in the TOML layout (``config_from_dict``:
    ``{"hoist": {"m": 12000.0}}`` is the defaults with that mass); anything else is refused in one line."""
    if isinstance(config, Config):
        return config
    if isinstance(config, dict):
        from hoist_mj.model.config_io import config_from_dict
        return config_from_dict(config)
    raise ParameterError(f"config = {_shown(config)} is invalid: allowed a Config (hoist_mj.params.default_config(), "
                         "load_config(path)) or a dict in the TOML layout, e.g. {'hoist': {'m': 12000.0}}")


def run(config: Config | dict, controller: Controller | str, plant=None, *, plant_kind: str = "prototype",
        damper=None, progress: Callable[[int, int], None] | None = None,
        observer: Callable[[int, object], None] | None = None, engine: str = "auto") -> SimResult:
    """Run one controller on one scenario and record every signal.

    Parameters
    ----------
    config : hoist, fault, scenario: a :class:`Config`, or a dict in the TOML layout applied over the
        defaults (``{"hoist": {"m": 12000.0}, "faults": [...]}``, as :func:`hoist_mj.model.config_io.config_from_dict`).
    controller : a :class:`controllers.Controller` or a registry name (``controllers.NAMES``).
        Anything else (``None``, a dict, a number) is a one-line ``ParameterError`` saying what is allowed.
    plant : an existing plant to reuse (it is reset); else one of ``plant_kind``
        (``hoist_mj.sim.plants.PLANTS``) is built.
    damper : the actuation (``hoist_mj.sim.actuation``: MR dampers, none, an
        ideal force actuator) or its name; by default the kind the controller
        names in ``controller.actuator``.
    progress : optional ``callback(tick, n_ticks)``, called every 100 ticks.
    observer : optional ``callback(tick, plant)`` at every tick, after the forces
        are set and before the plant advances (e.g. to keep joint positions for
        an animation); a run with an observer uses the Python engine.
    engine : ``"auto"`` (compiled when the controller and the actuation have
        kernels, else Python) or ``"python"`` (always the Python engine).

    The scenario's ``damper`` (lag of the effective current behind the command)
    and ``sensors`` (noise, bias, estimated velocities) sit between the plant,
    the controller and the damper model; both are ideal by default and then
    change nothing.  ``current`` records the commanded currents.

    Returns
    -------
    SimResult with the signals of ``hoist_mj.sim.plant.SIGNAL_UNITS`` (per tick)
    and meta (controller, actuator, plant, engine that ran, wall time, the plant's events).
    """
    if engine not in ENGINES:
        raise ParameterError(f"engine = {engine!r} is invalid: allowed one of {', '.join(map(repr, ENGINES))}")
    config = _as_config(config)
    if isinstance(controller, str):
        controller = make_controller(controller, config)
    elif not isinstance(controller, Controller):
        from controllers import NAMES
        raise ParameterError(f"controller = {_shown(controller)} is invalid: allowed a controllers.Controller "
                             f"or a registry name ({', '.join(NAMES)})")
    if isinstance(plant, str):
        raise ParameterError(f"plant = {plant!r} is invalid: allowed a plant object or None; to choose the kind, "
                             f"plant_kind={plant!r}")
    if plant is None:
        plant = make_plant(config, plant_kind)
    if damper is None:
        damper = controller.actuator
    actuation = make_actuation(damper) if isinstance(damper, str) else damper
    parts = TickParts(config, actuation)
    controller.reset()
    parts.reset()
    currents = np.zeros((config.scenario.n_ticks + 1, 4))
    keep_current = actuation.records_current
    name = controller.name
    observe, command_forces = parts.observe, parts.forces

    def forces_for(k: int, r) -> np.ndarray:
        cmd, force = command_forces(controller(observe(r)), name, k, r)
        if keep_current:
            currents[k] = cmd
        return force

    label = f"with controller {name!r}"
    wall0 = time.perf_counter()
    compiled_form = None
    if engine == "auto" and observer is None:
        from hoist_mj.sim import compiled

        compiled_form = compiled.compiled_parts(plant, controller, actuation, parts.lag, parts.sensors,
                                                config.scenario.n_ticks)
    if compiled_form is not None:
        rec = compiled.run_compiled(*compiled_form, config, controller, actuation, label=label, progress=progress)
        command = rec.pop("command")
        if keep_current:
            currents[:] = command
    else:
        rec = record_run(plant, config, forces_for, label=label, observer=observer, progress=progress)
    wall = time.perf_counter() - wall0
    rec["current"] = currents
    meta = {"controller": name, "actuator": actuation.name, "plant": type(plant).__name__,
            "engine": "python" if compiled_form is None else "compiled", "wall_time_s": wall,
            "ticks": config.scenario.n_ticks, "control_period_s": config.scenario.control_period,
            "physics_substeps": config.scenario.substeps, "events": plant.events(rec).as_dict()}
    return SimResult(rec, {k: SIGNAL_UNITS[k] for k in rec}, meta)


class TickParts:
    """What sits between the plant, the controller and the forces in one control tick (the Python engine's parts).

    ``observe(readings)`` gives the controller's :class:`controllers.Observation`:
    the plant's own values, or what the scenario's ``sensors`` measure of them.
    ``forces(commands, who, tick, readings)`` checks the commands with the
    actuation (the loop's one error message for NaN, a wrong shape or a value
    out of range, naming ``who`` and the tick) and returns ``(commands, forces)``:
    the checked commands and the forces (N) of the actuation at the readings'
    true stroke and rate, through the scenario's ``damper`` lag (MR dampers only).
    ``reset()`` before each run.  :func:`run` steps a plant with these, and so does
    :class:`hoist_mj.envs.SemiActiveEnv`, one tick per ``step``.

    ``ideal`` is True when the lag and the sensors are ideal (then both are out of the path).
    """

    def __init__(self, config: Config, actuation):
        sc = config.scenario
        self.actuation = actuation
        # Realism (ideal by default, and then not in the path at all): the dampers' lag behind
        # their current command, and what the sensors give the controller instead of the truth.
        lagged = actuation.records_current and not sc.damper.ideal
        self.lag = DamperLag(sc.damper, sc.control_period) if lagged else None
        self.sensors = None if sc.sensors.ideal else Sensors(sc.sensors, sc.control_period)
        self.ideal = self.lag is None and self.sensors is None
        # Chosen once, not tested every tick.
        self.observe = Observation.from_readings if self.sensors is None else self._measured

    def reset(self) -> None:
        self.actuation.reset()
        for part in (self.lag, self.sensors):
            if part is not None:
                part.reset()

    def _measured(self, r) -> Observation:
        m = self.sensors.observe(r.acc, r.container_v_at_shoe, r.container_v_at_shoe - r.shoe_v, r.deflection,
                                 r.deflection_rate)
        return Observation(t=r.t, acc=m.acc, v=m.v, vr=m.vr, deflection=m.deflection,
                           deflection_rate=m.deflection_rate)

    def forces(self, commands, who: str, tick: int, r) -> tuple[np.ndarray, np.ndarray]:
        act = self.actuation
        cmd = act.check(commands, who, tick, r.t)
        # The damper acts on its effective current (lagged) at the true stroke and rate.
        lag = self.lag
        return cmd, act.forces(cmd if lag is None else lag.step(cmd), r.deflection, r.deflection_rate)
