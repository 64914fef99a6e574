"""The environment's reward: per tick, so that an episode's return is minus the benchmark's score of the run.

The controller benchmark (:mod:`hoist_mj.studies.benchmark`) scores a run by
``W_RMS * rms / rms_none + W_MAX * peak / peak_none``: the RMS and the largest
``|a|`` of the container's lateral acceleration over the post-passage window
(``hoist_mj.studies.metrics.window_mask``: after the last shoe has passed the
last fault), each divided by the uncontrolled run's on the same scenario.
With ``a_k`` the acceleration recorded at tick ``k`` (under the forces chosen
there), ``S_k`` the sum of ``a_j^2`` and ``P_k`` the largest ``|a_j|`` over the
window ticks ``j <= k``, and ``N`` the number of window ticks, the score after
tick ``k`` so far is

    s_k = W_RMS * sqrt(S_k / N) / rms_none + W_MAX * P_k / peak_none

and the ``"score"`` reward of tick ``k`` is ``-(s_k - s_(k-1))`` (0 before the
window).  The sum telescopes: over a whole episode the return is ``-s_n``,
minus the run's score exactly (to rounding).  Optional penalties, also per tick:

* ``energy_penalty`` (score per J) times the damper energy of the tick,
  ``sum_i f_i * d(delta_i)/dt * T`` (the dampers' dissipated work, the
  benchmark's "damper energy" by the rectangle rule);
* ``chatter_penalty`` (score per A/s) times the tick's share of the
  benchmark's chatter, ``mean_i |I_i,k - I_i,k-1| / duration``: over an
  episode it sums to the run's chatter (A/s) exactly.

``"squared"`` is a denser alternative: ``-(a_k / rms_none)^2 / N`` at every tick
(before the window too), the squared-RMS part of the objective over the whole run.
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.params import Config

#: Reward kinds (see the module docstring).
REWARDS = ("score", "squared")


def baseline_metrics(config: Config, plant) -> dict[str, float]:
    """``{"rms", "peak"}`` (m/s^2) of the uncontrolled run over the window, on ``plant`` (reset after):
    the benchmark's normalisation (:func:`hoist_mj.studies.benchmark.evaluate` of ``none``)."""
    from hoist_mj.sim import loop
    from hoist_mj.studies.metrics import window_mask

    res = loop.run(config, "none", plant)
    a = res["acc"][window_mask(res.t, config)]
    return {"rms": float(np.sqrt(np.mean(a * a))), "peak": float(np.max(np.abs(a)))}


class Reward:
    """Per-tick reward of one scenario (see the module docstring); ``reset()`` before each episode.

    Parameters
    ----------
    config : the scenario.
    baseline : ``{"rms", "peak"}`` of its uncontrolled run (m/s^2), :func:`baseline_metrics`.
    kind : one of :data:`REWARDS`.
    energy_penalty : score per J of damper energy (>= 0).
    chatter_penalty : score per A/s of chatter (>= 0).
    """

    def __init__(self, config: Config, baseline: dict, kind: str = "score", energy_penalty: float = 0.0,
                 chatter_penalty: float = 0.0):
        from hoist_mj.studies.benchmark import W_MAX, W_RMS
        from hoist_mj.studies.metrics import window_mask

        if kind not in REWARDS:
            raise ParameterError(f"reward = {kind!r} is invalid: allowed one of {', '.join(map(repr, REWARDS))}")
        sc = config.scenario
        t = np.arange(sc.n_ticks + 1) * sc.control_period
        window = window_mask(t, config)
        self.first = int(np.argmax(window))
        self.n_window = int(window.sum())
        self.kind = kind
        self.dt = sc.control_period
        self._rms = W_RMS / baseline["rms"]
        self._peak = W_MAX / baseline["peak"]
        self._squared = 1.0 / (baseline["rms"] ** 2 * self.n_window)
        self.energy_penalty = float(energy_penalty)
        self._chatter = float(chatter_penalty) / (4.0 * float(t[-1] - t[0]))
        self.reset()

    def reset(self) -> None:
        self._sum_sq = 0.0
        self._peak_so_far = 0.0
        self._score = 0.0
        self._prev = None

    @property
    def score(self) -> float:
        """The benchmark's score of the ticks so far (its value for the run once the episode has ended)."""
        return self._score

    def step(self, k: int, acc: float, command: np.ndarray, force: np.ndarray, deflection_rate: np.ndarray) -> float:
        """The reward of tick ``k``: acceleration ``acc`` (m/s^2) under the forces ``force`` (N) chosen from
        ``command`` (A), at the dampers' stroke rates ``deflection_rate`` (m/s)."""
        r = 0.0
        if self.kind == "squared":
            r = -acc * acc * self._squared
        if k >= self.first:
            self._sum_sq += acc * acc
            self._peak_so_far = max(self._peak_so_far, abs(acc))
            s = self._rms * math.sqrt(self._sum_sq / self.n_window) + self._peak * self._peak_so_far
            if self.kind == "score":
                r = self._score - s
            self._score = s
        if self.energy_penalty:
            r -= self.energy_penalty * float(np.dot(force, deflection_rate)) * self.dt
        if self._chatter:
            c = command.tolist()
            if self._prev is not None:
                p = self._prev
                r -= self._chatter * (abs(c[0] - p[0]) + abs(c[1] - p[1]) + abs(c[2] - p[2]) + abs(c[3] - p[3]))
            self._prev = c
        return r
