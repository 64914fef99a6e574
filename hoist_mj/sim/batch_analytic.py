"""Many analytic closed-loop runs at once: the calibration's fast path, on the compiled engine's own parts.

One call runs ``B`` copies of the analytic plant (``hoist_mj.model.statespace``),
each with its own hoist parameters, through the same scenario length under one
controller, each copy on the compiled engine exactly as ``cosim.run(config,
controller, plant_kind="analytic")`` runs it: the plant's compiled loop
(``AnalyticPlant.compiled``, :mod:`hoist_mj.kernels.analytic_loop`), the law's
own kernel (``controllers.make(name, config).kernel()``: one copy of each law,
the same PID as everywhere), the actuation the law names, and the scenario's
damper lag and sensor chain when they are not ideal.  Nothing here knows a
law: any registered controller with a compiled form runs.

What a batch shares: the guide excitation, sampled once per distinct value of
everything it depends on (:func:`hoist_mj.model.guide.excitation_key`: the
shoes' heights, the roller radius and the whole scenario, every fault and the
hoisting cycle included).  The per-run work that is left (the plant's
matrices, its exact discretisation, the compiled run) is what ``cosim.run``
does, minus the events and the recording of every signal.

All units SI: accelerations m/s^2, velocities m/s, forces N.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import controllers
from hoist_mj.errors import ParameterError
from hoist_mj.model.damper_dynamics import DamperLag
from hoist_mj.model.guide import excitation_key, sampled_excitation
from hoist_mj.model.params import Config, HoistParams
from hoist_mj.model.sensors import Sensors
from hoist_mj.sim.actuation import make_actuation

#: Every registered controller (each has a compiled form; one without one is refused when run).
CONTROLLERS = controllers.NAMES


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


def _one_run(config: Config, controller: str, kwargs: dict, excitation: np.ndarray) -> dict[str, np.ndarray]:
    from hoist_mj.sim.analytic import AnalyticPlant
    from hoist_mj.sim.compiled import compiled_parts

    law = controllers.make(controller, config, **kwargs)
    actuation = make_actuation(law.actuator)
    sc = config.scenario
    lag = DamperLag(sc.damper, sc.control_period) if actuation.records_current and not sc.damper.ideal else None
    sensors = None if sc.sensors.ideal else Sensors(sc.sensors, sc.control_period)
    plant = AnalyticPlant(config, excitation=excitation)
    parts = compiled_parts(plant, law, actuation, lag, sensors, sc.n_ticks)
    if parts is None:
        raise ParameterError(f"controller = {controller!r} is invalid for a batch: it has no compiled form")
    form, chain = parts

    def refused(command, k):
        actuation.check(command, law.name, k, k * sc.control_period)

    return form.run(chain, label=f"with controller {controller!r}", refused=refused)


def run_batch(configs: Config | Sequence[Config], controller: str, *, hoists: Sequence[HoistParams] | None = None,
              controller_kwargs: dict | None = None) -> BatchResult:
    """Run ``controller`` on the analytic plant of each configuration.

    Parameters
    ----------
    configs : the ``B`` configurations (hoist, fault, scenario), or one configuration
        combined with ``hoists``.  All must share the control period and the number
        of ticks; hoist, faults, hoisting cycle and realism may differ.
    controller : a registry name (``controllers.NAMES``).
    hoists : with a single ``configs``: the ``B`` hoists to run on its fault and scenario.
    controller_kwargs : constructor arguments of that controller, as for
        ``controllers.make`` (fuzzy gains; PID gains, ``filter_coefficient``,
        ``discretization``, ``integral_limit``).

    Raises ``ParameterError`` (a ``ValueError``) for an unknown controller, an empty batch, configurations
    of different lengths or periods, or bad controller arguments (the controller's
    own checks), ``ControllerError`` if the law's commands are refused, and
    ``SimulationError`` (the plant's, naming the tick) if a run diverges.
    """
    if not isinstance(controller, str) or controller not in CONTROLLERS:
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
    kwargs = dict(controller_kwargs or {})
    controllers.make(controller, configs[0], **kwargs)  # bad arguments fail here, before any run
    n = scenario.n_ticks + 1
    excitations: dict = {}
    acc, v_c, x_c = (np.empty((len(configs), n)) for _ in range(3))
    min_rf = np.empty(len(configs))
    for b, c in enumerate(configs):
        key = excitation_key(c.hoist, c.scenario)
        if key not in excitations:
            excitations[key] = sampled_excitation(c.hoist, c.scenario)
        rec = _one_run(c, controller, kwargs, excitations[key])
        acc[b], v_c[b], x_c[b] = rec["acc"], rec["v_c"], rec["x_c"]
        min_rf[b] = rec["roller_force"].min()
    return BatchResult(np.arange(n) * scenario.control_period, acc, v_c, x_c, min_rf)
