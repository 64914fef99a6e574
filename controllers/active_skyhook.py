"""Active skyhook: an ideal force actuator at each shoe, the reference no damper law can match in kind.

Karnopp's skyhook (Karnopp, Crosby & Harwood 1974) asks for a force on the
container of ``-c_sky V`` at each shoe, ``V`` being the container's lateral
velocity there, as if a damper tied it to a fixed point in the sky.  A
semi-active damper can give that force only when ``V`` and ``V_r`` share a sign
(``controllers.skyhook``); an ideal force actuator in the damper's place gives
it always.  This law is that actuator: it returns forces (N), not currents,
and says so with ``actuator = "ideal_force"``.

Sign.  Actuator force ``f_i > 0`` pushes shoe ``i`` and the container apart, as
a damper force does, so the container receives ``s_i f_i`` with side sign
``s = (+1, -1, +1, -1)`` (``hoist_mj.model.guide.shoe_side_signs``; the container
column of ``-Sᵀ`` in ``hoist_mj.model.statespace``).  The law is therefore
``f_i = -s_i c_sky V_i``: each actuator puts ``-c_sky V_i`` on the container.
The four together put ``-c_sky Σ V_i`` on its lateral motion and
``-c_sky Σ h_i V_i`` on its pitch (``h_i`` the shoe heights), damping both.

Force bound.  A real actuator has a rating; without one the "ideal" reference
would win by unbounded force.  Each force is clipped to ``±force_limit``,
by default the MR damper's own capacity (its force at 1 A and 0.2 m/s stroke
rate, ``controllers.pid.default_integral_limit``, ~1.7 kN), so the reference
has the dampers' force but not their passivity.  (Bounded, it is a reference,
not an optimum: a clipped skyhook is not the best any actuator could do.)

Default ``c_sky`` (:func:`default_sky_damping`): the four actuators together
give the container's lowest (translation) mode of the analytic model a damping
ratio of ``1/√2``, the flattest-response choice for a damped oscillator.

Reference: D. Karnopp, M. J. Crosby, R. A. Harwood, "Vibration control using
semi-active force generators", Journal of Engineering for Industry 96 (1974)
619-626.
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.model.guide import shoe_side_signs
from hoist_mj.model.params import HoistParams

from .base import N_SHOES, Controller, Observation, check_positive
from .pid import default_integral_limit

#: Damping ratio the default skyhook coefficient gives the container's translation mode.
SKY_DAMPING_RATIO = 1.0 / math.sqrt(2.0)


def default_sky_damping(hoist: HoistParams | None = None, damping_ratio: float = SKY_DAMPING_RATIO) -> float:
    """Skyhook coefficient per shoe (N s/m): ``2 ζ m ω_1 / 4``.

    ``ω_1`` (rad/s) is the undamped frequency of the analytic model's lowest
    translation mode (``hoist_mj.model.statespace.modal_summary``), ``m`` the
    container mass (kg); four shoes share the total ``2 ζ m ω_1``.
    """
    # Imported here: scipy is loaded only when a default is needed.
    from hoist_mj.model.statespace import modal_summary

    hoist = hoist if hoist is not None else HoistParams()
    mode = next(md for md in modal_summary(hoist) if md.kind == "translation")
    return 2.0 * damping_ratio * hoist.m * (2.0 * math.pi * mode.frequency_hz) / N_SHOES


class ActiveSkyhook(Controller):
    """Ideal force actuators: ``f_i = clip(-s_i c_sky V_i, ±force_limit)`` (N).

    Parameters
    ----------
    config : hoist_mj.model.params.Config, optional
        Source of the hoist for the default ``c_sky``.
    c_sky : float, optional
        Skyhook coefficient per shoe (N s/m, > 0); default :func:`default_sky_damping`.
    force_limit : float, optional
        Actuator rating (N, > 0); default the MR damper's capacity
        (``controllers.pid.default_integral_limit``).

    Stateless.  The command is four forces in N, not currents: the loop must
    apply them as they are (``actuator = "ideal_force"``).
    """

    name = "active_skyhook"
    actuator = "ideal_force"

    def __init__(self, config=None, c_sky: float | None = None, force_limit: float | None = None):
        if c_sky is None:
            c_sky = default_sky_damping(config.hoist if config is not None else None)
        if force_limit is None:
            force_limit = default_integral_limit()
        self.c_sky = check_positive("ActiveSkyhook", "c_sky", c_sky, "N*s/m")
        self.force_limit = check_positive("ActiveSkyhook", "force_limit", force_limit, "N")
        self._gain = -shoe_side_signs() * self.c_sky  # f_i = -s_i c_sky V_i

    def __call__(self, obs: Observation) -> np.ndarray:
        return np.clip(self._gain * obs.v, -self.force_limit, self.force_limit)

    def kernel(self):
        if not self.kernel_matches(ActiveSkyhook):
            return None
        from controllers.kernels.active_skyhook import active_skyhook
        from hoist_kernels.parts import LawKernel

        return LawKernel(active_skyhook, params=np.append(self._gain, self.force_limit), state=np.zeros(0))

    def __repr__(self) -> str:
        return f"ActiveSkyhook(c_sky={self.c_sky:g}, force_limit={self.force_limit:g})"
