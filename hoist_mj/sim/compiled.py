"""The compiled engine of the control loop: the same run as ``record_run``, every part of each tick in numba.

:func:`run_compiled` records exactly the signals of
:func:`hoist_mj.sim.plant.record_run` driven by ``hoist_mj.sim.loop.run``,
when every part of the run offers its compiled form through a public method:

* the plant, ``plant.compiled()``: its closed loop (``run(chain, ...)``), e.g.
  :meth:`hoist_mj.sim.prototype.Prototype.compiled` (MuJoCo's step functions
  called by address from one compiled loop, :mod:`hoist_mj.kernels.prototype_loop`)
  and :meth:`hoist_mj.sim.analytic.AnalyticPlant.compiled` (the whole closed
  loop in compiled calls, :mod:`hoist_mj.kernels.analytic_loop`);
* the law, ``controller.kernel()`` (:mod:`controllers.kernels`);
* the actuation, ``actuation.kernel()`` (:mod:`hoist_mj.kernels.actuation`);
* the damper lag, ``DamperLag.kernel()``, and the sensor chain,
  ``Sensors.kernel(n_ticks)``, when the scenario has them
  (:mod:`hoist_mj.kernels.damper_lag`, :mod:`hoist_mj.kernels.sensors`).

The engine knows no plant and no law by name: it asks each part for its
compiled form, in an order that lets a Python-only run never import numba
(the plant first, whose question needs no numba, then the law), joins the
parts into one :class:`hoist_kernels.chain.Chain` and lets the plant run it.
Any part without a compiled form (a user-written ``Controller``, a subclass
that changes a method, a plant without ``compiled``) sends the run to the
Python engine.

Failures are the Python path's, word for word: the loop stops and says where,
and the actuation's own ``check`` (or the plant's own divergence check)
raises the message.  The Python objects' state is not advanced by a compiled
run (their kernels kept the state); ``loop.run`` resets them before every run
either way.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hoist_mj.model.guide import shoe_excitation
from hoist_mj.model.params import Config


def compiled_parts(plant, controller, actuation, lag=None, sensors=None, n_ticks: int = 0):
    """``(plant_form, chain)`` when every part of this run has a compiled form, else ``None`` (then it runs in Python).

    ``lag``, ``sensors``: the run's ``DamperLag`` and ``Sensors`` objects, or
    ``None`` where the scenario has none (ideal); ``n_ticks``: the run's length,
    for the sensors' noise table.
    """
    form_of = getattr(plant, "compiled", None)
    form = form_of() if callable(form_of) else None
    if form is None:
        return None
    law = controller.kernel()
    if law is None:
        return None
    act_of = getattr(actuation, "kernel", None)
    act = act_of() if callable(act_of) else None
    if act is None:
        return None
    lag_k = sensors_k = None
    if lag is not None:
        lag_k = lag.kernel()
        if lag_k is None:
            return None
    if sensors is not None:
        sensors_k = sensors.kernel(n_ticks)
        if sensors_k is None:
            return None
    from hoist_kernels.chain import Chain

    return form, Chain(law, act, sensors=sensors_k, lag=lag_k)


def run_compiled(form, chain, config: Config, controller, actuation, *, label: str,
                 progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
    """The signals of one run (as ``record_run``), with the commands in ``rec["command"]``."""

    def refused(command: np.ndarray, k: int) -> None:
        """Raise the actuation's own error for commands its kernel refused at tick ``k``."""
        actuation.check(command, controller.name, k, k * config.scenario.control_period)

    rec = form.run(chain, label=label, progress=progress, refused=refused)
    rec["t"] = np.arange(config.scenario.n_ticks + 1) * config.scenario.control_period
    if "guide_x" not in rec:  # a plant that sampled the excitation already gives it
        rec["guide_x"] = shoe_excitation(rec["t"], config.hoist, config.scenario)[0]
    return rec
