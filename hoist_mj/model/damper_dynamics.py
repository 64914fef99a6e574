"""The MR damper's delay: a first-order lag of its effective current behind the commanded current.

Where the delay sits.  An MR damper's fluid responds in about a millisecond;
the force follows its command far more slowly because the coil current and
the magnetic field take time to build up and to decay, and eddy currents in
the steel slow the field further, more so when it decays (X. Guan, P. Guo,
J. Ou, "Study of the response time of MR dampers", Proc. SPIE; a large-scale
damper, tested and modelled by finite elements).  A fast
current driver brings the coil current to 95 % of its target in 0.44-1.88 ms
(Sci. Rep. 13:17509, 2023); Dyke et al.'s clipped-optimal studies pass the
command through a first-order filter of rate η = 50 s⁻¹, a 20 ms time
constant (Dyke, Spencer, Sain & Carlson, Smart Mater. Struct. 5 (1996)
565-575); an MR damper built for automotive suspensions measured 15.4 ms to
switch on and 13.9 ms to switch off (63.2 % of the step; ASME IDETC/CIE 2003,
"response time of MR dampers" for vehicle suspensions).

So the lag acts on the current, not on the force: the *effective* current
``I_e`` (the one whose steady field the damper has now) follows the command
``I_c`` through

    τ dI_e/dt = I_c − I_e,    τ = time_constant_up where I_c > I_e, else time_constant_down,

and the damper force is the tanh model (``hoist_mj.model.mr_damper``) at ``I_e`` and
the present stroke and stroke rate.  A lag on the force instead would let a
damper keep pushing after its stroke rate reversed, which a passive device
cannot; with the lag on the current the force still follows the stroke at
once, as the fluid does.

Discretisation.  The command is held over each control period ``T``, so the
lag is solved exactly there: with ``a = exp(−T/τ)``,

    I_e(t_k+1) = I_c + (I_e(t_k) − I_c) a                                   (state)
    mean over [t_k, t_k+1) = I_c + (I_e(t_k) − I_c) (τ/T)(1 − a)            (applied)

The loop holds one force per period, so the damper is given the period's mean
effective current.  The direction (up or down) is fixed for the whole period
by the sign of ``I_c − I_e(t_k)``: the exponential approaches ``I_c`` without
crossing it.  ``τ = 0`` is the ideal damper of the paper: the command passes
through unchanged, bit for bit.

Defaults.  :class:`DamperDynamicsParams` defaults to ideal (``τ = 0``), so the
paper's numbers reproduce; :meth:`DamperDynamicsParams.realistic` gives
``τ = 20 ms`` both ways, Dyke et al.'s η = 50 s⁻¹ (the measured 15.4 / 13.9 ms
above are of the same order; the sources quantify no up/down asymmetry for a
damper of this ~1 kN size, so none is assumed).

Compiled form.  :meth:`DamperLag.kernel` describes the same lag for the
compiled engine (:mod:`hoist_mj.kernels.damper_lag`: the two factors of each
direction as data, the four effective currents as state), which runs it with
the same operations in the same order, so both engines give the same currents
to the last bit (``tests/sim/test_realism_compiled.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoist_mj.model.fields import check_positive, value_error
from hoist_mj.model.fields import param as _f
from hoist_mj.model.fields import validate_numbers as _validate_numbers

#: Realistic time constant (s): Dyke et al. (1996), η = 50 s⁻¹.
REALISTIC_TIME_CONSTANT = 0.02


@dataclass(frozen=True)
class DamperDynamicsParams:
    """Time constants of the effective current's first-order lag (s); 0 means ideal (no lag)."""

    time_constant_up: float = _f(0.0, "s", "lag of the effective current while it rises towards the command "
                                 "(0 = follows at once)", "nonnegative")
    time_constant_down: float = _f(0.0, "s", "lag while it decays towards the command (eddy currents make "
                                   "it the slower one in large dampers; 0 = follows at once)", "nonnegative")

    def __post_init__(self) -> None:
        _validate_numbers(self)

    @property
    def ideal(self) -> bool:
        """True when both time constants are zero: the damper follows its command within the tick."""
        return self.time_constant_up == 0.0 and self.time_constant_down == 0.0

    @classmethod
    def realistic(cls) -> DamperDynamicsParams:
        """20 ms both ways (Dyke et al. 1996, η = 50 s⁻¹)."""
        return cls(REALISTIC_TIME_CONSTANT, REALISTIC_TIME_CONSTANT)


def _coefficients(tau: float, period: float) -> tuple[float, float]:
    """(state factor a = exp(-T/τ), mean factor (τ/T)(1 - a)); (0, 0) for τ = 0."""
    if tau == 0.0:
        return 0.0, 0.0
    a = math.exp(-period / tau)
    return a, (tau / period) * (-math.expm1(-period / tau))


class DamperLag:
    """Per-tick lag of the four dampers' effective currents.

    Parameters
    ----------
    params : DamperDynamicsParams
    control_period : float
        ``T`` (s, > 0), the period over which each command is held.

    ``step(command)`` takes the four commanded currents (A, already checked by
    the loop to lie in [0, 1]) and returns the four currents to give the damper
    model over the coming period (A, the period means); ``state`` holds the
    effective currents at the end of that period.  ``reset()`` returns every
    damper to 0 A (de-energised, as at the start of a run).
    """

    def __init__(self, params: DamperDynamicsParams, control_period: float):
        if not isinstance(params, DamperDynamicsParams):
            raise value_error("DamperLag", "params", params, "", "a DamperDynamicsParams")
        period = check_positive("DamperLag", "control_period", control_period, "s")
        self.params = params
        self.control_period = period
        self.ideal = params.ideal
        self._up = _coefficients(params.time_constant_up, period)
        self._down = _coefficients(params.time_constant_down, period)
        self.reset()

    def reset(self) -> None:
        self._state = [0.0] * 4

    @property
    def state(self) -> np.ndarray:
        """Effective currents (A) at the end of the last period stepped."""
        return np.array(self._state)

    def step(self, command) -> np.ndarray:
        """Currents (A) the damper model should use over the period starting now."""
        if self.ideal:
            cmd = np.asarray(command, dtype=float)
            self._state = cmd.tolist()
            return cmd
        applied = [0.0] * 4
        state = self._state
        for i, c in enumerate(np.asarray(command, dtype=float).tolist()):
            y = state[i]
            a, b = self._up if c > y else self._down
            gap = y - c
            applied[i] = c + gap * b
            state[i] = c + gap * a
        return np.array(applied)

    def kernel(self):
        """The compiled form of this lag (a ``hoist_kernels.parts.StageKernel`` of
        :mod:`hoist_mj.kernels.damper_lag`), state at reset; ``None`` for a subclass that lags otherwise.

        The compiled engine calls it between the actuator's check of the commands
        and its forces, as the Python engine calls :meth:`step`.
        """
        kind = type(self)
        if kind.step is not DamperLag.step or kind.reset is not DamperLag.reset:
            return None
        from hoist_kernels.parts import StageKernel
        from hoist_mj.kernels import damper_lag as lk

        return StageKernel(lk.lag, params=lk.params(self._up, self._down), state=np.zeros(lk.STATE_SIZE))

    def __repr__(self) -> str:
        p = self.params
        return (f"DamperLag(time_constant_up={p.time_constant_up:g} s, time_constant_down={p.time_constant_down:g} s, "
                f"control_period={self.control_period:g} s)")
