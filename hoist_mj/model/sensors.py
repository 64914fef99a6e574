"""What the controller measures: accelerometer noise and bias, and velocities obtained as a real system obtains them.

Sensors, per control tick (SI throughout):

* ``acc``: an accelerometer at the container's centre of mass, the reading
  ``a + b + σ_a n`` (bias ``b`` = ``acc_bias``, white Gaussian noise of RMS
  ``σ_a`` = ``acc_noise`` per sample at the control rate);
* ``v`` (``V_i``, the container's absolute lateral velocity at shoe ``i``):
  from an accelerometer on the container at each shoe, with the same bias and
  noise specification (independent noise), through a **leaky integrator**
  ``dV̂/dt = a_meas − ω_c V̂``, ``ω_c = 2π highpass_hz``.  A pure integrator
  would turn the bias into a ramp and the noise into a random walk; the leak
  bounds both (a bias gives the constant offset ``b/ω_c``) at the price of a
  high-pass ``s/(s + ω_c)`` on the true velocity: gain and phase lead below
  the cut-off.  The default 0.1 Hz sits a decade below the container's lowest
  mode (0.95 Hz on the default hoist: gain 0.995, lead 6°);
* ``deflection`` (``δ_i``): a stroke sensor across each damper (a displacement
  transducer, as MR-damper installations carry), reading ``δ + σ_δ n``;
* ``deflection_rate`` and ``vr``: the stroke reading **differentiated and
  low-pass filtered**, ``(δ̂_k − δ̂_(k−1))/T`` through a first-order low-pass at
  ``rate_lowpass_hz``; ``V_r,i = −s_i δ̇_i`` (``s`` the side signs: on side A
  ``δ̇ = −V_r``, on side B ``+V_r``, ``hoist_mj.model.guide``).

Why each source.  ``V`` is an absolute velocity: only an inertial sensor
measures it on a moving conveyance, so it comes from accelerometers.  ``V_r``
is relative, and the damper's own stroke sensor measures it without drift;
integrating two accelerometers (container and shoe) would double the drift,
and the shoe's accelerometer would ride the roller's impacts on every guide
joint.  Differentiating amplifies the stroke noise, hence the low-pass: the
rate's noise RMS is ``σ_δ ((1 − β)/T) sqrt(2/(1 + β))`` (below), ``≈ σ_δ ω_f``
for ``ω_f T << 1`` (5 mm/s for 10 µm at 100 Hz).

Discretisation (exact for inputs held over each period ``T``):

* leaky integrator: the period's mean acceleration is exactly
  ``(V_k − V_(k−1))/T``; held over the period, ``V̂_k = α V̂_(k−1) + g a_meas``,
  ``α = exp(−ω_c T)``, ``g = (1 − α)/ω_c``; transfer function from the true
  velocity ``H_v(z) = (g/T)(1 − z⁻¹)/(1 − α z⁻¹)``;
* stroke-rate filter: ``r_k = β r_(k−1) + (1 − β) d_k``, ``β = exp(−ω_f T)``;
  ``H_r(z) = ((1 − β)/T)(1 − z⁻¹)/(1 − β z⁻¹)``.

The first tick after ``reset()`` has no previous sample: the integrator and
the rate filter start at zero (a run starts at rest).

Ideal (the defaults): no noise, no bias, ``velocities = "true"``; then
``observe`` returns its inputs unchanged, bit for bit, and the paper's
numbers reproduce.  :meth:`SensorParams.realistic` gives a documented
starting point for realistic sensing.

Noise is drawn from ``numpy.random.default_rng(seed)``, nine standard normals
per tick (centre-of-mass accelerometer, four shoe accelerometers, four stroke
sensors, in that order) whatever the settings, so the same seed gives the same
noise on a channel whether or not the others use theirs.

Compiled form.  :meth:`Sensors.kernel` describes the same chain for the
compiled engine (:mod:`hoist_mj.kernels.sensors`): the filter constants and a
noise table drawn before the run from the same generator in the same blocks
(``_BLOCK`` ticks of ``N_CHANNELS`` normals), so tick ``k`` reads the numbers
:meth:`Sensors.observe` would draw at its ``k``-th call; the kernel repeats
``observe``'s operations in the same order, and the two engines agree to the
last bit (``tests/sim/test_realism_compiled.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hoist_mj.model.fields import check_positive, value_error
from hoist_mj.model.fields import param as _f
from hoist_mj.model.fields import validate_numbers as _validate_numbers
from hoist_mj.model.shoes import shoe_side_signs

VELOCITY_SOURCES = ("true", "estimated")
#: Standard normals drawn per tick: CoM accelerometer, 4 shoe accelerometers, 4 stroke sensors.
N_CHANNELS = 9
_BLOCK = 1024  # ticks of noise drawn at once (one generator call per block, not per tick)

#: Realistic accelerometer noise (m/s^2 RMS): an ADXL357-class ±10 g MEMS
#: accelerometer, 80 ug/sqrt(Hz) (Analog Devices ADXL356/357 data sheet) over a
#: 500 Hz bandwidth, RMS = density * sqrt(1.6 * bandwidth) (first-order roll-off)
#: = 2.26 mg.
REALISTIC_ACC_NOISE = 80e-6 * math.sqrt(1.6 * 500.0) * 9.80665
#: Realistic bias (m/s^2): the same data sheet's maximum 0 g offset drift,
#: 0.75 mg/degC, over 1 degC of temperature change since the last zeroing.
REALISTIC_ACC_BIAS = 0.75e-3 * 9.80665
#: Realistic stroke-sensor noise (m RMS): an assumption, 0.01 % of a 100 mm
#: transducer range (no public source gives a figure for this installation).
REALISTIC_STROKE_NOISE = 1e-5


@dataclass(frozen=True)
class SensorParams:
    """Accelerometers, stroke sensors and how velocities are obtained (ideal by default)."""

    acc_noise: float = _f(0.0, "m/s^2", "accelerometer noise: RMS of white Gaussian noise per control-tick "
                          "sample", "nonnegative")
    acc_bias: float = _f(0.0, "m/s^2", "accelerometer bias, the same on every accelerometer", "any")
    stroke_noise: float = _f(0.0, "m", "stroke-sensor noise: RMS per control-tick sample", "nonnegative")
    seed: int = field(default=0, metadata={"unit": "-", "doc": "seed of the noise generator (integer >= 0)"})
    velocities: str = field(default="true", metadata={
        "unit": "-", "doc": "'true': V, V_r and the stroke rate are the plant's own; 'estimated': V from "
                            "leaky-integrated accelerometers, V_r and the stroke rate from the differentiated, "
                            "filtered stroke sensor"})
    highpass_hz: float = _f(0.1, "Hz", "cut-off of the leaky integrator turning accelerometers into V "
                            "(velocities = 'estimated')")
    rate_lowpass_hz: float = _f(100.0, "Hz", "low-pass cut-off on the differentiated stroke (velocities = "
                                "'estimated')")

    def __post_init__(self) -> None:
        _validate_numbers(self)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise value_error("SensorParams", "seed", self.seed, "", "an integer >= 0")
        if self.velocities not in VELOCITY_SOURCES:
            raise value_error("SensorParams", "velocities", self.velocities, "", f"one of {VELOCITY_SOURCES}")

    @property
    def ideal(self) -> bool:
        """True when the controller sees the plant's own values."""
        return (self.acc_noise == 0.0 and self.acc_bias == 0.0 and self.stroke_noise == 0.0
                and self.velocities == "true")

    @classmethod
    def realistic(cls, seed: int = 0) -> SensorParams:
        """MEMS accelerometers (noise and 1 degC of bias drift from a data sheet), an assumed stroke-sensor
        noise, estimated velocities with the default filters."""
        return cls(acc_noise=REALISTIC_ACC_NOISE, acc_bias=REALISTIC_ACC_BIAS, stroke_noise=REALISTIC_STROKE_NOISE,
                   seed=seed, velocities="estimated")


class Measured(NamedTuple):
    """One tick of sensor readings, the fields of ``controllers.Observation`` (SI)."""

    acc: float              # m/s^2
    v: np.ndarray           # m/s, (4,)
    vr: np.ndarray          # m/s, (4,)
    deflection: np.ndarray  # m, (4,)
    deflection_rate: np.ndarray  # m/s, (4,)


class Sensors:
    """Per-tick sensor model: ``observe(true values) -> Measured``; ``reset()`` before each run.

    Parameters
    ----------
    params : SensorParams
    control_period : float
        ``T`` (s, > 0), the sampling period; ``rate_lowpass_hz`` must stay at or
        below the Nyquist frequency ``1/(2T)``.
    """

    def __init__(self, params: SensorParams, control_period: float):
        if not isinstance(params, SensorParams):
            raise value_error("Sensors", "params", params, "", "a SensorParams")
        period = check_positive("Sensors", "control_period", control_period, "s")
        nyquist = 0.5 / period
        if params.rate_lowpass_hz > nyquist:
            raise value_error("SensorParams", "rate_lowpass_hz", params.rate_lowpass_hz, "Hz",
                              f"a cut-off at or below the Nyquist frequency {nyquist:g} Hz of the "
                              f"{period:g} s sampling")
        self.params = params
        self.control_period = period
        self.ideal = params.ideal
        self.estimated = params.velocities == "estimated"
        wc = 2.0 * math.pi * params.highpass_hz
        self._alpha = math.exp(-wc * period)
        self._g = -math.expm1(-wc * period) / wc
        self._beta = math.exp(-2.0 * math.pi * params.rate_lowpass_hz * period)
        self._neg_side = -shoe_side_signs()
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.params.seed)
        self._noise: list[list[float]] = []
        self._row = 0
        self._first = True
        # Filter states as plain floats, four per list: the per-tick path
        # avoids numpy's per-call overhead on four-element arrays.
        self._v_prev = [0.0] * 4
        self._v_hat = [0.0] * 4
        self._d_prev = [0.0] * 4
        self._rate = [0.0] * 4

    def _next_noise(self) -> list[float]:
        if self._row >= len(self._noise):
            self._noise = self._rng.standard_normal((_BLOCK, N_CHANNELS)).tolist()
            self._row = 0
        row = self._noise[self._row]
        self._row += 1
        return row

    def observe(self, acc: float, v: np.ndarray, vr: np.ndarray, deflection: np.ndarray,
                deflection_rate: np.ndarray) -> Measured:
        """The readings (SI) for the plant's true values at this tick; advances the filters one tick."""
        if self.ideal:
            return Measured(acc, v, vr, deflection, deflection_rate)
        p = self.params
        n = self._next_noise()
        acc_m = float(acc) + p.acc_bias + p.acc_noise * n[0]
        if p.stroke_noise:
            sd = p.stroke_noise
            d = [x + sd * e for x, e in zip(np.asarray(deflection, dtype=float).tolist(), n[5:9])]
            d_m = np.array(d)
        else:
            d, d_m = None, deflection
        first, self._first = self._first, False
        if not self.estimated:
            return Measured(acc_m, v, vr, d_m, deflection_rate)
        vl = np.asarray(v, dtype=float).tolist()
        if d is None:
            d = np.asarray(deflection, dtype=float).tolist()
        if not first:
            T, bias, sa = self.control_period, p.acc_bias, p.acc_noise
            alpha, g, beta = self._alpha, self._g, self._beta
            vp, vh, dp, rt = self._v_prev, self._v_hat, self._d_prev, self._rate
            for i in range(4):
                vh[i] = alpha * vh[i] + g * ((vl[i] - vp[i]) / T + bias + sa * n[1 + i])
                rt[i] = beta * rt[i] + (1.0 - beta) * ((d[i] - dp[i]) / T)
        self._v_prev, self._d_prev = vl, d
        rate = np.array(self._rate)
        return Measured(acc_m, np.array(self._v_hat), self._neg_side * rate, d_m, rate)

    def noise_table(self, n_ticks: int) -> np.ndarray:
        """The standard normals ``observe`` draws over ``n_ticks + 1`` ticks after ``reset()``, one row per tick
        (shape ``(rows, N_CHANNELS)``, ``rows >= n_ticks + 1``: whole blocks, as drawn)."""
        rng = np.random.default_rng(self.params.seed)
        blocks = -(-(int(n_ticks) + 1) // _BLOCK)
        return np.concatenate([rng.standard_normal((_BLOCK, N_CHANNELS)) for _ in range(blocks)])

    def kernel(self, n_ticks: int):
        """The compiled form of this chain for a run of ``n_ticks`` (a ``hoist_kernels.parts.StageKernel`` of
        :mod:`hoist_mj.kernels.sensors`), state at reset; ``None`` for a subclass that measures otherwise."""
        kind = type(self)
        if kind.observe is not Sensors.observe or kind.reset is not Sensors.reset:
            return None
        from hoist_kernels.parts import StageKernel
        from hoist_mj.kernels import sensors as sk

        p = self.params
        noise = np.zeros((0, N_CHANNELS)) if self.ideal else self.noise_table(n_ticks)
        params = sk.params(self.control_period, p.acc_bias, p.acc_noise, p.stroke_noise, self.estimated, self.ideal,
                           self._alpha, self._g, self._beta, self._neg_side, noise)
        return StageKernel(sk.sensors, params=params, state=sk.reset_state())

    def __repr__(self) -> str:
        return f"Sensors({self.params}, control_period={self.control_period:g})"
