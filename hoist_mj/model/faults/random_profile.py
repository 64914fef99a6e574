"""Random guide irregularity: a stationary Gaussian profile with a power-law spectrum, reproducible from a seed.

No spectrum of mine-guide irregularity is published; the form here is the one
road and rail unevenness are specified with (ISO 8608: one-sided displacement
PSD ``G(n) = G(n0) (n / n0)^-w`` in spatial frequency ``n`` (cycles/m), with
waviness ``w = 2`` as its default), band-limited to wavelengths between
``wavelength_min`` and ``wavelength_max`` and scaled to a given RMS.

The profile is a sum of ``N_COMPONENTS`` cosines (the spectral-representation
method, Shinozuka & Deodatis 1991): the band is cut into bins equally spaced in
``log n``; each bin gets one cosine at a frequency drawn inside it, with the
bin's share of the power, and a phase drawn uniformly.  Both draws come from
``numpy.random.Generator(PCG64(seed))``, whose stream numpy keeps the same on
every platform, so a seed gives the same guide on every machine.  The sum of
many independent random-phase cosines is Gaussian to a good approximation
(central limit), stationary, with exactly the requested RMS over the band.
Between ``start`` and ``end`` the profile is faded in and out with a half-cosine
over ``min(wavelength_max / 2, (end - start) / 4)`` at each end, so the face
rejoins the line without a step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from hoist_mj.model.faults.base import Fault
from hoist_mj.model.fields import param, value_error

#: Cosines in the sum (enough for a Gaussian amplitude distribution: kurtosis within ~1 % of 3).
N_COMPONENTS = 256
#: Grid of the spline used for long arrays of heights, per shortest wavelength.
SAMPLES_PER_WAVELENGTH = 100
#: ISO 8608's waviness (the exponent of the displacement PSD), the default.
DEFAULT_EXPONENT = 2.0
#: Most grid points of one fault's spline (``(end - start) / wavelength_min * SAMPLES_PER_WAVELENGTH``):
#: building it costs ~256 cosines a point, ~10 s for 500 000 on a loaded 2-core machine (47 s measured for
#: 2 million), so a longer stretch or a shorter wavelength is refused when the fault is made, not minutes later.
MAX_SPLINE_POINTS = 500_000
#: Allowed exponents: ISO 8608 takes 2, measured road and rail profiles lie within about 1.5-3.5; the
#: further out, the more of the RMS sits at one end of the band (at 400, all of it in the longest wavelength).
EXPONENT_RANGE = (0.0, 10.0)


@dataclass(frozen=True)
class RandomIrregularity(Fault):
    """Random irregularity of one guide between ``start`` and ``end`` (see the module docstring)."""

    kind = "random"
    distributed = True
    start_field = "start"

    rms: float = param(0.001, "m", "RMS offset over the band")
    wavelength_min: float = param(0.5, "m", "shortest wavelength in the band")
    wavelength_max: float = param(20.0, "m", "longest wavelength in the band")
    seed: int = field(default=0, metadata={"unit": "-", "doc": "seed of numpy's PCG64 generator (integer >= 0)"})
    start: float = param(10.0, "m", "height along the shaft where the irregularity starts", "any")
    end: float = param(60.0, "m", "height along the shaft where it ends", "any")
    exponent: float = param(DEFAULT_EXPONENT, "-", "PSD exponent w in G(n) ~ n^-w (ISO 8608 default 2)", "any")

    def _check(self) -> None:
        label = self.label()
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise value_error(label, "seed", self.seed, "", "an integer >= 0")
        if self.wavelength_max <= self.wavelength_min:
            raise value_error(label, "wavelength_max", self.wavelength_max, "m",
                              f"> wavelength_min ({self.wavelength_min:g} m)")
        if self.end <= self.start:
            raise value_error(label, "end", self.end, "m", f"> start ({self.start:g} m)")
        lo, hi = EXPONENT_RANGE
        if not lo <= self.exponent <= hi:
            raise value_error(label, "exponent", self.exponent, "", f"{lo:g} to {hi:g} (ISO 8608: 2; measured "
                              "road and rail profiles about 1.5-3.5; beyond, one end of the band carries the RMS)")
        shortest = (self.end - self.start) * SAMPLES_PER_WAVELENGTH / MAX_SPLINE_POINTS
        if self.wavelength_min < shortest:
            raise value_error(label, "wavelength_min", self.wavelength_min, "m",
                              f">= {shortest:.3g} m for this {self.end - self.start:g} m stretch (the face is "
                              f"sampled {SAMPLES_PER_WAVELENGTH} times per shortest wavelength, at most "
                              f"{MAX_SPLINE_POINTS} samples a fault: split a longer stretch into several faults)")

    def span(self):
        return self.start, self.end

    @cached_property
    def components(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Amplitudes (m), spatial frequencies (cycles/m) and phases (rad) of the cosines."""
        rng = np.random.Generator(np.random.PCG64(self.seed))
        lo, hi = math.log(1.0 / self.wavelength_max), math.log(1.0 / self.wavelength_min)
        edges = np.linspace(lo, hi, N_COMPONENTS + 1)
        log_n = edges[:-1] + rng.random(N_COMPONENTS) * np.diff(edges)
        n = np.exp(log_n)
        phase = 2.0 * np.pi * rng.random(N_COMPONENTS)
        # Power in a log bin: G(n) dn = G(n) n dlog(n), with equal dlog(n); in logs, scaled to its largest,
        # so no exponent of the allowed range overflows whatever the band.
        log_power = (1.0 - self.exponent) * log_n
        power = np.exp(log_power - log_power.max())
        amp = np.sqrt(2.0 * power / power.sum()) * self.rms  # sum(amp^2 / 2) = rms^2
        return amp, n, phase

    @cached_property
    def taper_length(self) -> float:
        """Length (m) of the half-cosine fade at each end."""
        return min(0.5 * self.wavelength_max, 0.25 * (self.end - self.start))

    def cosine_sum(self, z: np.ndarray) -> np.ndarray:
        """The sum of cosines (m) at heights ``z`` (m), evaluated directly."""
        amp, n, phase = self.components
        val = np.empty(z.size)
        for j in range(0, z.size, 8192):  # bounded memory: 8192 x N_COMPONENTS at a time
            val[j:j + 8192] = np.cos(2.0 * np.pi * n * z[j:j + 8192, None] + phase) @ amp
        return val

    @cached_property
    def _spline(self):
        """The sum on a grid of ``wavelength_min / SAMPLES_PER_WAVELENGTH`` as a cubic spline.

        Interpolation error of a cosine sampled 100 times a wavelength:
        ``(2 pi / 100)^4 / 384`` of its amplitude, 4e-8: far below anything the models resolve.
        """
        from scipy.interpolate import CubicSpline
        dz = self.wavelength_min / SAMPLES_PER_WAVELENGTH
        zg = np.linspace(self.start, self.end, int(np.ceil((self.end - self.start) / dz)) + 1)
        return CubicSpline(zg, self.cosine_sum(zg))

    def offset(self, z, left=False):
        z = np.asarray(z, dtype=float)
        out = np.zeros(z.shape)
        inside = (z > self.start) & (z < self.end)
        zi = z[inside]
        if zi.size:
            # Long arrays (a whole guide) through the spline; a few points directly.
            val = self._spline(zi) if zi.size > 4096 else self.cosine_sum(zi)
            fade = np.minimum(zi - self.start, self.end - zi) / self.taper_length
            w = np.where(fade < 1.0, 0.5 - 0.5 * np.cos(np.pi * np.clip(fade, 0.0, 1.0)), 1.0)
            out[inside] = val * w
        return out

    @property
    def encounters(self) -> float:
        """One disturbance per shortest wavelength along the stretch."""
        return max(1.0, (self.end - self.start) / self.wavelength_min)

    def feature_length(self):
        return self.wavelength_min / (2.0 * math.pi)

    #: Its shortest crests (measured: 1.4 ticks of them read 8 % off, 2.8 ticks 3 %).
    event_ticks = 4.0

    def event_length(self, R):
        return 0.5 * self.wavelength_min  # a crest of the shortest wave above half its height

    def peak_offset(self):
        return 5.0 * self.rms  # as check_with: a Gaussian reaches 5 sigma over 6e-7 of its length

    def resolution_error(self, index, max_samples, per_feature):
        from hoist_mj.model.faults.base import label_of
        span = self.end - self.start
        need = per_feature * 2.0 * math.pi * span / max_samples
        return value_error(f"{label_of(self, index)}: RandomIrregularity", "wavelength_min", self.wavelength_min,
                           "m", f">= {need:.3g} m over its {span:g} m (the roller path is computed from "
                           f"{per_feature} face samples per radian of the shortest wave, at most {max_samples:,} "
                           "per guide), or a shorter stretch")

    def vertices(self, segment_length):
        return np.linspace(self.start, self.end, max(2, math.ceil((self.end - self.start) / segment_length) + 1))

    def check_with(self, hoist) -> None:
        # A Gaussian reaches 5 sigma rarely enough (6e-7 of the length) to call it the largest offset.
        if 5.0 * self.rms >= hoist.shoe_travel:
            raise value_error(self.label(), "rms", self.rms, "m",
                              f"5 * rms < shoe_travel ({hoist.shoe_travel:g} m): the shoe would hit its end stop")
