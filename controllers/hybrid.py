"""Hybrid skyhook-groundhook (Goncalves & Ahmadian 2003): a blend of the two demands, weight ``alpha``.

Per shoe, with ``V`` the container's lateral velocity at the shoe, ``V_r`` =
container − shoe velocity and the shoe's own velocity ``ẋ_i = V − V_r``:

* ``σ_sky = V`` where ``V V_r > 0``, else 0 (the skyhook can be obeyed);
* ``σ_gnd = −ẋ_i`` where ``−ẋ_i V_r > 0``, else 0 (the groundhook can be obeyed);
* demand ``F = G (alpha σ_sky + (1 − alpha) σ_gnd)`` (N), with gain ``G`` (N s/m).

Both ``σ`` carry the sign of ``V_r``, so ``F`` does too: it is the force the
damper should resist its stroke with.  ``alpha = 1`` is a continuous skyhook
(container force ``−G V``), ``alpha = 0`` a continuous groundhook (shoe force
``−G ẋ_i``).  This is Goncalves & Ahmadian's
``F_sa = G [α σ_sky + (1 − α) σ_gnd]``, with their body and wheel velocities
``v_1, v_2`` read as ``V`` and ``ẋ_i`` and ``v_12`` as ``V_r``.

Sign (as in ``controllers.skyhook`` and ``controllers.groundhook``): a damper
puts ``−c V_r`` on the container and ``+c V_r`` on its shoe, whatever its side,
and its own force in the plant's convention (+ pushes shoe and container
apart) is ``f_i = −s_i F`` with side sign ``s = (+1, −1, +1, −1)``, which has the
sign of the stroke rate ``δ̇_i = −s_i V_r``.  That force goes through the inverse
damper model (``hoist_mj.model.mr_damper.inverse_current``) at the shoe's stroke and
stroke rate; a force beyond the damper's reach saturates to 0 or 1 A there.
Where ``F = 0`` (neither law can be obeyed) the current is 0 A directly: the
inverse model would otherwise look for the small current that cancels the
damper's 0 A force, which is not "off".  With a very large ``G`` every demand
saturates and the law becomes the on-off skyhook (``alpha = 1``) or groundhook
(``alpha = 0``); the tests hold it to that.

Defaults: ``alpha = 0.5`` (an equal blend: the paper gives no weight for a
hoist, so the middle of the range, left to tuning), ``G`` = the active
skyhook's coefficient
(``controllers.active_skyhook.default_sky_damping``, ~21 kN s/m per shoe), so
that ``alpha = 1`` asks the damper for what the active reference applies.

Reference: F. D. Goncalves, M. Ahmadian, "A hybrid control policy for
semi-active vehicle suspensions", Shock and Vibration 10 (2003) 59-69.
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.model import mr_damper
from hoist_mj.model.guide import shoe_side_signs

from .active_skyhook import default_sky_damping
from .base import CURRENT_MIN, Controller, Observation, check_positive


class HybridSkyGround(Controller):
    """Skyhook-groundhook blend through the inverse damper model.

    Parameters
    ----------
    config : hoist_mj.model.params.Config, optional
        Source of the hoist for the default gain.
    alpha : float
        Blend weight in [0, 1] (1 = skyhook, 0 = groundhook).
    gain : float, optional
        ``G`` (N s/m, > 0); default :func:`controllers.active_skyhook.default_sky_damping`.

    Stateless.  After each call ``desired_force`` holds the four requested
    damper forces (N, plant convention, 0 where the law is off).
    """

    name = "hybrid"

    def __init__(self, config=None, alpha: float = 0.5, gain: float | None = None):
        try:
            alpha = float(alpha)
        except (TypeError, ValueError):
            raise ValueError(f"HybridSkyGround.alpha = {alpha!r} is invalid: allowed a number in [0, 1]") from None
        if not (math.isfinite(alpha) and 0.0 <= alpha <= 1.0):
            raise ValueError(f"HybridSkyGround.alpha = {alpha} is invalid: allowed a number in [0, 1] "
                             "(1 = skyhook, 0 = groundhook)")
        self.alpha = alpha
        if gain is None:
            gain = default_sky_damping(config.hoist if config is not None else None)
        self.gain = check_positive("HybridSkyGround", "gain", gain, "N*s/m")
        self.side_sign = shoe_side_signs()
        self._neg_side = (-self.side_sign).tolist()
        self.desired_force = np.zeros(len(self.side_sign))

    def reset(self) -> None:
        self.desired_force = np.zeros(len(self.side_sign))

    def __call__(self, obs: Observation) -> np.ndarray:
        # Plain floats per damper: four numpy calls per shoe would cost more than the law.
        a, g = self.alpha, self.gain
        inv = mr_damper.inverse_current_scalar
        v, vr = obs.v.tolist(), obs.vr.tolist()
        d, dr = obs.deflection.tolist(), obs.deflection_rate.tolist()
        forces, currents = [0.0] * 4, [CURRENT_MIN] * 4
        for i in range(4):
            sky = v[i] if v[i] * vr[i] > 0.0 else 0.0
            shoe_v = v[i] - vr[i]
            gnd = -shoe_v if -shoe_v * vr[i] > 0.0 else 0.0
            demand = g * (a * sky + (1.0 - a) * gnd)
            if demand != 0.0:
                f = self._neg_side[i] * demand
                forces[i] = f
                currents[i] = inv(f, d[i], dr[i])
        self.desired_force = np.array(forces)
        return np.array(currents)

    def kernel(self):
        if not self.kernel_matches(HybridSkyGround):
            return None
        from controllers.kernels import hybrid as hk
        from hoist_kernels.parts import LawKernel

        return LawKernel(hk.hybrid, params=hk.params(self.alpha, self.gain, CURRENT_MIN, self._neg_side),
                         state=np.zeros(0))

    def __repr__(self) -> str:
        return f"HybridSkyGround(alpha={self.alpha:g}, gain={self.gain:g})"
