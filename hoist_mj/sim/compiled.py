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

A caller that chooses the commands itself, one tick per call (the Gymnasium
environment, :mod:`hoist_mj.envs`), asks the plant's compiled form for
``command_ticks(chain, monitor, out_size)`` instead of ``run``: a
:class:`CommandTicks` stepping the same compiled tick cut at the law
(:mod:`hoist_kernels.tick`: each plant's ``command_tick`` and ``observe_tick``
kernels, built from the pieces of its ``run_ticks``), with a monitor part
that sees each tick's acceleration, roller forces, commands and forces.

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
    return _parts(plant, controller, actuation, lag, sensors, n_ticks)


def command_parts(plant, actuation, lag=None, sensors=None, n_ticks: int = 0):
    """``(plant_form, chain)`` for a run whose commands come from outside (no law; :class:`CommandTicks`), or
    ``None`` when a part has no compiled form or the plant's form cannot step one tick per call."""
    found = _parts(plant, None, actuation, lag, sensors, n_ticks)
    if found is None or not callable(getattr(found[0], "command_ticks", None)):
        return None
    return found


def _parts(plant, controller, actuation, lag, sensors, n_ticks: int):
    form_of = getattr(plant, "compiled", None)
    form = form_of() if callable(form_of) else None
    if form is None:
        return None
    law = None
    if controller is not None:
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


class CommandTicks:
    """A compiled run stepped one tick per :meth:`step` (``step(k, commands)``), the commands given each tick.

    The shared part of each plant's form (``plant.compiled().command_ticks(chain, monitor, out_size)``):
    the chain packed once (a law-less :class:`hoist_kernels.chain.Chain`: its sensor chain, actuator and
    damper lag), the monitor's parameters and state, the record it reads and its ``out`` buffer, and the
    table of their addresses (:func:`hoist_kernels.tick.pack`).  Views, valid for the object's life:
    :attr:`command` (the four commands of the tick last stepped), :attr:`seen` (the observation the next
    commands answer: through the sensor chain if any), :attr:`force` (N), :attr:`record`
    (:data:`hoist_kernels.tick.REC_SIZE` values of the tick last stepped) and :attr:`out` (the monitor's).
    A plant's subclass gives :meth:`reset` (the plant at rest and tick 0 observed) and :meth:`step`.
    """

    def __init__(self, chain, monitor, out_size: int):
        from hoist_kernels import chain as ch
        from hoist_kernels import tick

        self.STOPPED, self.LAST = tick.STOPPED, tick.LAST
        self.chain_iw, self.chain_w = chain.pack()
        iw = self.chain_iw
        # What a reset restores: the stages' states (the parameters, a noise table among them, stay).
        self._states = [(int(iw[ch.C_SENSORS_STATE]), int(iw[ch.C_LAG_PARAMS])),
                        (int(iw[ch.C_LAG_STATE]), int(iw[ch.C_END]))]
        self._w0 = self.chain_w.copy()
        self.monitor_params = np.ascontiguousarray(monitor.params, dtype=np.float64).copy()
        self._monitor_state0 = np.ascontiguousarray(monitor.state, dtype=np.float64).copy()
        self.monitor_state = self._monitor_state0.copy()
        self.record = np.zeros(tick.REC_SIZE)
        self.out = np.zeros(out_size)
        self.x = tick.pack(self.chain_iw, self.chain_w, monitor, self.record, self.monitor_params,
                           self.monitor_state, self.out)
        w = self.chain_w
        self.command = w[ch.W_COMMAND:ch.W_COMMAND + 4]
        self.force = w[ch.W_FORCE:ch.W_FORCE + 4]
        seen = ch.W_TRUE if chain.sensors is None else ch.W_SEEN
        self.seen = w[seen:seen + ch.OBS_SIZE]
        self.true_obs = w[ch.W_TRUE:ch.W_TRUE + ch.OBS_SIZE]

    def _reset_states(self) -> None:
        from hoist_kernels.chain import W_HEAD

        w, w0 = self.chain_w, self._w0
        w[:W_HEAD] = w0[:W_HEAD]
        for a, b in self._states:
            w[a:b] = w0[a:b]
        self.monitor_state[:] = self._monitor_state0
        self.record[:] = 0.0
        self.out[:] = 0.0
