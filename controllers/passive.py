"""Uncontrolled cases: no damper at all, and a damper held at a constant current."""

from __future__ import annotations

import numpy as np

from .base import CURRENT_MAX, CURRENT_MIN, N_SHOES, Controller, Observation


class NoDamper(Controller):
    """The paper's no-control case: no damper fitted, so no damper force at all.

    Its ``actuator`` is ``"none"``: the loop fits no damper and applies zero
    force, not the damper model's 0 A force (which is not zero: the tanh yield
    term and the offset f0 remain).  The currents returned are zeros.
    """

    name = "none"
    actuator = "none"

    def __call__(self, obs: Observation) -> np.ndarray:
        return np.zeros(N_SHOES)

    def kernel(self):
        if not self.kernel_matches(NoDamper):
            return None
        from controllers.kernels.passive import constant
        from hoist_kernels.parts import LawKernel

        return LawKernel(constant, params=np.zeros(1), state=np.zeros(0))


class ConstantCurrent(Controller):
    """A fitted damper held at one current (A) on all four shoes."""

    def __init__(self, current: float, name: str | None = None):
        current = float(current)
        if not (CURRENT_MIN <= current <= CURRENT_MAX):
            raise ValueError(f"ConstantCurrent.current = {current} A is invalid: allowed "
                             f"{CURRENT_MIN} <= current <= {CURRENT_MAX} A")
        self.current = current
        self.name = name if name is not None else f"constant_{current:g}A"

    def __call__(self, obs: Observation) -> np.ndarray:
        return np.full(N_SHOES, self.current)

    def kernel(self):
        if not self.kernel_matches(ConstantCurrent):
            return None
        from controllers.kernels.passive import constant
        from hoist_kernels.parts import LawKernel

        return LawKernel(constant, params=np.array([self.current]), state=np.zeros(0))
