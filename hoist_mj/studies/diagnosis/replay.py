"""A controller that plays back a record's currents, tick by tick (Python and compiled alike).

Re-simulating a measured trip drives the dampers with the currents the trip's
own controller commanded (the record's ``current_i_A`` columns).  The record's
currents are commands; the damper's lag behind them does not depend on the
plant's state, so the diagnosis applies the config's ``[damper]`` lag once,
beforehand (:func:`hoist_mj.studies.diagnosis.channels.effective_currents`),
and plays back the currents the dampers acted on, with an ideal lag in the
run: the same forces, and the compiled engine can run it.
"""

from __future__ import annotations

import numpy as np

from controllers import Controller, Observation
from controllers.kernels import OBS_T, LawKernel, law_kernel
from hoist_mj.errors import ParameterError


@law_kernel
def replay(obs, params, state, command):
    """``params = [period, n, c_0 (4), c_1 (4), ...]``: the currents of tick ``round(t / period)``."""
    n = int(params[1])
    k = int(obs[OBS_T] / params[0] + 0.5)
    if k > n - 1:
        k = n - 1
    for i in range(4):
        command[i] = params[2 + 4 * k + i]
    return 0


class Replay(Controller):
    """Currents (A, ``(n, 4)``, one row per control tick of ``period`` s) played back in order."""

    name = "replay"

    def __init__(self, currents: np.ndarray, period: float):
        cur = np.asarray(currents, dtype=float)
        if cur.ndim != 2 or cur.shape[1] != 4 or len(cur) == 0:
            raise ParameterError(f"Replay.currents has shape {cur.shape}: allowed (n, 4), n >= 1")
        if not np.all(np.isfinite(cur)) or cur.min() < 0.0 or cur.max() > 1.0:
            raise ParameterError("Replay.currents: allowed finite currents in [0, 1] A")
        self.currents = cur
        self.period = float(period)

    def __call__(self, obs: Observation) -> np.ndarray:
        k = min(int(obs.t / self.period + 0.5), len(self.currents) - 1)
        return self.currents[k].copy()

    def kernel(self):
        if not self.kernel_matches(Replay):
            return None
        params = np.concatenate([[self.period, float(len(self.currents))], self.currents.ravel()])
        return LawKernel(replay, params=params, state=np.zeros(0))
