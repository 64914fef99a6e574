"""PID semi-active control through the inverse damper model (the source paper, Section V-A).

The source paper ("Semi-active control of horizontal vibrations for mine
hoisting containers using fuzzy skyhook control strategy", Section V-A)
builds a PID on the container's lateral acceleration in Simulink, ``u = K_p e + (1/K_i) ∫e dt + K_d de/dt`` with
``K_p = 4200``, ``K_i = 1/28200`` (an integral gain of 28200) and ``K_d = 50``,
and turns the desired force into damper currents through the inverse damper
model.  Error ``e = a - 0``: the container's lateral acceleration at its centre
of mass (m/s², +x).

The derivative: Simulink's PID Controller block
-----------------------------------------------
Simulink's PID Controller block (parallel form) never differentiates its input
raw: its derivative term is ``D · N s / (s + N)``, a first-order filter with
the *filter coefficient* ``N``, default ``N = 100`` (1/s) (MathWorks, "PID
Controller" block reference: "Filter coefficient (N)", default 100).  So the
paper's controller, built from that block with the three gains it reports,
is ``P + I/s + D N s/(s + N)`` with ``N = 100`` 1/s; that is the default here
(``filter_coefficient=100.0``).  ``filter_coefficient=None`` gives the raw
backward difference ``(e_k - e_(k-1)) / T`` instead (zero on the first tick
after ``reset()``) -- the limit ``N -> ∞`` of the backward-Euler filter.

Discretisation at the control period ``T``
------------------------------------------
The paper ran a *continuous* block inside an Adams/Simulink co-simulation that
exchanged data every 1 ms (its Section V-B): the accelerometer signal reaching
the block is held between exchanges, and Simulink's solver integrates the
block's two states (integrator ``z`` and filter ``f``) across each hold.  For
a held input that solution is the exact zero-order-hold (ZOH) discretisation,
so the default ``discretization="zoh"`` is that reading:

* filter ``f_(k+1) = a f_k + (1 - a) e_k`` with ``a = exp(-N T)``, derivative
  ``d_k = N (e_k - f_k)`` (the sampled continuous response: a unit step gives
  ``d_k = N exp(-N k T)``);
* integrator ``z_(k+1) = z_k + T e_k`` (exact for a held input; the output at
  ``t_k`` uses ``z_k``, which the present sample has not yet entered).

The other reading is Simulink's *Discrete-time* PID block, whose default
integrator and filter methods are both Forward Euler
(``discretization="forward_euler"``: the same update with ``a = 1 - N T``,
stable for ``N T < 2``); ``"backward_euler"`` has both states take the
present sample (``z_k = z_(k-1) + T e_k``, ``f_k = (f_(k-1) + N T e_k) / (1 + N T)``)
and, with ``filter_coefficient=None``, is this project's earlier controller.
At ``N T = 0.1`` the three filters differ in their pole only (0.9048, 0.9000,
0.9091).  The filter state starts at 0 (Simulink's default initial condition).

Anti-windup by clamping: after each update the integral is clamped so that the
integral term ``K_i |z|`` never exceeds ``integral_limit`` (N).  A semi-active
damper is saturated much of the time (it cannot push in the direction its
stroke does not allow), so conditional integration would freeze the
integrator most of the run; a clamp bounds it at the most a damper could
deliver instead.

Desired force on the container ``u = -(K_p e + K_i z + K_d d)`` (N, +x).

Sign.  A container force opposing its acceleration, ``-K a``, turns
``m a = F_ext`` into ``(m + K) a = F_ext``: it acts as added mass and reduces
the acceleration.  Hence the minus sign: ``u`` is the force the dampers should
put on the container, with ``u < 0`` when ``a > 0``.

Distribution.  The container receives ``+f_1 + f_3 - f_2 - f_4`` (the paper's
eq 1), i.e. ``sum s_i f_i`` with side signs ``s = (+1, -1, +1, -1)``
(``hoist_mj.model.guide.shoe_side_signs``).  Each damper is asked for ``f_i = s_i u``
(as in the paper: every damper gets the desired force, with its sign), so all
four push the container the same way and their moments cancel for a
symmetric container.  Each ``f_i`` goes through
``hoist_mj.model.mr_damper.inverse_current(f_i, delta_i, ddelta_i/dt)``; a force the
damper cannot give at that stroke and rate saturates to 0 or 1 A there.
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.model import mr_damper
from hoist_mj.model.guide import shoe_side_signs
from hoist_mj.model.params import Scenario

from .base import Controller, Observation, check_positive

#: Stroke velocity (m/s) at which the default anti-windup limit is taken: the
#: edge of the relative-velocity universe of the fuzzy skyhook (the paper's
#: Section V-A), the largest stroke rate the paper designed its controllers for.
WINDUP_STROKE_RATE = 0.2

#: Simulink PID Controller block's default filter coefficient N (1/s).
DEFAULT_FILTER_COEFFICIENT = 100.0

#: How the integrator and the derivative filter are discretised at the control period.
DISCRETIZATIONS = ("zoh", "forward_euler", "backward_euler")


def default_integral_limit() -> float:
    """The largest force magnitude (N) the damper gives at 1 A, zero stroke and ±WINDUP_STROKE_RATE."""
    f = mr_damper.force(0.0, np.array([-WINDUP_STROKE_RATE, WINDUP_STROKE_RATE]), 1.0)
    return float(np.max(np.abs(f)))


def filter_pole(filter_coefficient: float, control_period: float, discretization: str) -> float:
    """Discrete pole of the derivative filter ``N s / (s + N)`` at period ``T`` (dimensionless).

    ``zoh``: ``exp(-N T)``; ``forward_euler``: ``1 - N T``; ``backward_euler``: ``1 / (1 + N T)``.
    """
    nt = filter_coefficient * control_period
    if discretization == "zoh":
        return math.exp(-nt)
    if discretization == "forward_euler":
        return 1.0 - nt
    return 1.0 / (1.0 + nt)


class PIDSemiActive(Controller):
    """PID on the container acceleration, realised by the four MR dampers.

    Parameters
    ----------
    config : hoist_mj.model.params.Config, optional
        Source of the control period (``config.scenario.control_period``, s)
        when ``control_period`` is not given.
    kp : float
        Proportional gain, N per m/s² (paper: 4200).
    ki : float
        Integral gain, N per m/s (paper: K_i = 1/28200 in ``(1/K_i) ∫e``, so 28200).
    kd : float
        Derivative gain, N per m/s³ (paper: 50).
    control_period : float, optional
        Tick period ``T`` (s); default from ``config``, else the default
        ``Scenario().control_period``.
    integral_limit : float, optional
        Anti-windup clamp on ``|K_i z|`` (N); default
        :func:`default_integral_limit`.
    filter_coefficient : float or None
        ``N`` (1/s) of the derivative filter ``N s / (s + N)``; default 100, the
        Simulink block's default.  ``None``: raw backward difference of the error.
    discretization : str
        One of :data:`DISCRETIZATIONS` (see the module docstring); default
        ``"zoh"``, the continuous block on the held 1 ms samples.

    After each call, ``desired_force`` holds the four requested damper forces
    (N, ``s_i u``), ``u`` the desired container force (N) and ``derivative``
    the (filtered) error derivative used (m/s³).

    The paper's controller is the default; this project's earlier controller
    (raw derivative, backward-Euler integral) is
    ``PIDSemiActive(filter_coefficient=None, discretization="backward_euler")``.
    """

    name = "pid"

    def __init__(self, config=None, kp: float = 4200.0, ki: float = 28200.0, kd: float = 50.0,
                 control_period: float | None = None, integral_limit: float | None = None,
                 filter_coefficient: float | None = DEFAULT_FILTER_COEFFICIENT, discretization: str = "zoh"):
        self.kp = check_positive("PIDSemiActive", "kp", kp, "N/(m/s^2)", allow_zero=True)
        self.ki = check_positive("PIDSemiActive", "ki", ki, "N/(m/s)", allow_zero=True)
        self.kd = check_positive("PIDSemiActive", "kd", kd, "N/(m/s^3)", allow_zero=True)
        if control_period is None:
            control_period = (config.scenario if config is not None else Scenario()).control_period
        self.control_period = check_positive("PIDSemiActive", "control_period", control_period, "s")
        if integral_limit is None:
            integral_limit = default_integral_limit()
        self.integral_limit = check_positive("PIDSemiActive", "integral_limit", integral_limit, "N",
                                             allow_zero=True)
        if not isinstance(discretization, str) or discretization not in DISCRETIZATIONS:
            raise ValueError(f"PIDSemiActive.discretization = {discretization!r} is invalid: allowed one of "
                             f"{', '.join(DISCRETIZATIONS)}")
        self.discretization = discretization
        if filter_coefficient is not None:
            filter_coefficient = check_positive("PIDSemiActive", "filter_coefficient", filter_coefficient, "1/s")
            nt = filter_coefficient * self.control_period
            if discretization == "forward_euler" and nt >= 2.0:
                raise ValueError(
                    f"PIDSemiActive.filter_coefficient = {filter_coefficient:g} 1/s is invalid with "
                    f"discretization 'forward_euler' at control_period {self.control_period:g} s: allowed "
                    f"N * control_period < 2 (here {nt:g}), where the forward-Euler filter is stable; "
                    "use 'zoh' or 'backward_euler' for a faster filter")
        self.filter_coefficient = filter_coefficient
        self._pole = (None if filter_coefficient is None
                      else filter_pole(filter_coefficient, self.control_period, discretization))
        self.side_sign = shoe_side_signs()
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0  # m/s
        self.filter_state = 0.0  # m/s^2, the low-passed error (Simulink's initial condition 0)
        self._prev_error: float | None = None
        self.u = 0.0
        self.derivative = 0.0
        self.desired_force = np.zeros(len(self.side_sign))

    def _clamp(self, z: float) -> float:
        if self.ki > 0:
            z_max = self.integral_limit / self.ki
            return min(max(z, -z_max), z_max)
        return z

    def __call__(self, obs: Observation) -> np.ndarray:
        e = obs.acc
        T = self.control_period
        N = self.filter_coefficient
        backward = self.discretization == "backward_euler"
        if backward:  # the present sample enters both states before the output
            self.integral = self._clamp(self.integral + e * T)
        z = self.integral
        if N is None:
            de = 0.0 if self._prev_error is None else (e - self._prev_error) / T
        elif backward:
            self.filter_state = (self.filter_state + N * T * e) / (1.0 + N * T)
            de = N * (e - self.filter_state)
        else:  # zoh / forward Euler: output from the states at t_k, then advance them over the hold
            de = N * (e - self.filter_state)
            self.filter_state = self._pole * self.filter_state + (1.0 - self._pole) * e
        if not backward:
            self.integral = self._clamp(self.integral + e * T)
        self._prev_error = e
        self.derivative = de
        self.u = -(self.kp * e + self.ki * z + self.kd * de)
        self.desired_force = self.side_sign * self.u
        # Per damper in plain Python floats (the vectorized inverse costs ~70 µs
        # a tick in numpy call overhead; this one ~6 µs; the tests hold them equal).
        inv = mr_damper.inverse_current_scalar
        f, d, dr = self.desired_force.tolist(), obs.deflection.tolist(), obs.deflection_rate.tolist()
        return np.array([inv(f[0], d[0], dr[0]), inv(f[1], d[1], dr[1]), inv(f[2], d[2], dr[2]),
                         inv(f[3], d[3], dr[3])])

    def kernel(self):
        """The compiled law (``controllers.kernels.pid``) with this object's gains, filter and limit; state at reset."""
        if not self.kernel_matches(PIDSemiActive):
            return None
        from controllers.kernels import pid as pk
        from hoist_kernels.parts import LawKernel

        n_filter = getattr(self, "filter_coefficient", None)  # None: the raw difference
        discretization = getattr(self, "discretization", "backward_euler")
        params = pk.params(self.kp, self.ki, self.kd, self.control_period, self.integral_limit, n_filter,
                           getattr(self, "_pole", None), discretization == "backward_euler", self.side_sign)
        return LawKernel(pk.pid, params=params, state=np.zeros(pk.STATE_SIZE), reads_acc=True)

    def __repr__(self) -> str:
        n = "None" if self.filter_coefficient is None else f"{self.filter_coefficient:g}"
        return (f"PIDSemiActive(kp={self.kp:g}, ki={self.ki:g}, kd={self.kd:g}, "
                f"control_period={self.control_period:g}, integral_limit={self.integral_limit:g}, "
                f"filter_coefficient={n}, discretization={self.discretization!r})")
