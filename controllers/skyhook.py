"""On-off skyhook (docs/paper.md §6, the quarter model of the paper's Fig 11).

Full current when ``V * V_r > 0``, zero otherwise, per shoe, with ``V`` the
container's lateral velocity at the shoe and ``V_r`` = container − shoe velocity.

Why the same condition holds on both guides.  The damper resists its stroke
rate: ``f_i ≈ c δ̇_i`` with ``c >= 0`` (``hoist_mj.model.mr_damper``; + pushes shoe
and container apart).  The container receives ``+f_1 + f_3 - f_2 - f_4``
(docs/paper.md §2).
  * Side A (shoes 1, 3): ``δ_i = x_i - a_i`` so ``δ̇_i = -V_r``, and the
    container gets ``+f_i ≈ -c V_r``.
  * Side B (shoes 2, 4): ``δ_i = a_i - x_i`` so ``δ̇_i = +V_r``, and the
    container gets ``-f_i ≈ -c V_r``.
Either way a damper puts ``-c V_r`` on the container, whatever its side.  The
skyhook wants ``-c_sky V``; a passive ``c >= 0`` can match its sign only when
``V`` and ``V_r`` share a sign, so the law is ``V V_r > 0`` on every shoe.
"""

from __future__ import annotations

import numpy as np

from .base import CURRENT_MAX, CURRENT_MIN, Controller, Observation


class Skyhook(Controller):
    """On-off skyhook: 1 A where ``V V_r > 0``, else 0 A (``V V_r = 0`` counts as off)."""

    name = "skyhook"

    def __call__(self, obs: Observation) -> np.ndarray:
        return np.where(obs.v * obs.vr > 0.0, CURRENT_MAX, CURRENT_MIN)

    def kernel(self):
        if not self.kernel_matches(Skyhook):
            return None
        from controllers.kernels.skyhook import skyhook
        from hoist_kernels.parts import LawKernel

        return LawKernel(skyhook, params=np.array([CURRENT_MAX, CURRENT_MIN]), state=np.zeros(0))
