"""On-off groundhook: damp each shoe's own lateral motion (Valášek et al. 1997).

The groundhook is the skyhook's mirror: an ideal damper between the shoe and
the guide (the "ground"), pulling on the shoe with ``-c_gnd ẋ_i``.  A passive
damper between shoe and container can match that force only in sign, so the
on-off law switches the damper to full current when the force it puts on the
shoe opposes the shoe's velocity, and to zero current otherwise.

Sign.  With ``V`` the container's lateral velocity at the shoe and ``V_r`` =
container − shoe velocity, the shoe moves at ``ẋ_i = V − V_r``.  The damper
resists its stroke rate, ``f_i ≈ c δ̇_i`` with ``c >= 0`` (``hoist_mj.model.mr_damper``,
+ pushes shoe and container apart), and shoe ``i`` receives ``-s_i f_i`` with
side sign ``s = (+1, -1, +1, -1)`` (the shoe columns of ``-Sᵀ`` in
``hoist_mj.model.statespace``):

* side A: ``δ̇_i = -V_r``, the shoe gets ``-f_i ≈ +c V_r``;
* side B: ``δ̇_i = +V_r``, the shoe gets ``+f_i ≈ +c V_r``.

So on either guide a damper pushes its shoe with ``+c V_r``, which opposes the
shoe's motion exactly when ``ẋ_i V_r < 0``: the law is ``(V − V_r) V_r < 0``
on every shoe (in vehicle terms ``v_2 v_12 < 0``, wheel velocity ``v_2`` and
body − wheel velocity ``v_12``; a zero product counts as off, as in
``controllers.skyhook``).

References: M. Valášek, M. Novák, Z. Šika, O. Vaculín, "Extended ground-hook —
new concept of semi-active control of truck's suspension", Vehicle System
Dynamics 27 (1997) 289-303; F. D. Goncalves, M. Ahmadian, "A hybrid control
policy for semi-active vehicle suspensions", Shock and Vibration 10 (2003)
59-69 (the on-off skyhook and groundhook it blends).
"""

from __future__ import annotations

import numpy as np

from .base import CURRENT_MAX, CURRENT_MIN, Controller, Observation


class Groundhook(Controller):
    """On-off groundhook: 1 A where ``(V − V_r) V_r < 0``, else 0 A (a zero product counts as off).

    No parameters and no state: the law is a switch on the sign of the
    damper's force on the shoe against the shoe's velocity.
    """

    name = "groundhook"

    def __call__(self, obs: Observation) -> np.ndarray:
        vr = obs.vr
        return np.where((obs.v - vr) * vr < 0.0, CURRENT_MAX, CURRENT_MIN)

    def kernel(self):
        if not self.kernel_matches(Groundhook):
            return None
        from controllers.kernels.groundhook import groundhook
        from hoist_kernels.parts import LawKernel

        return LawKernel(groundhook, params=np.array([CURRENT_MAX, CURRENT_MIN]), state=np.zeros(0))
