"""Random irregularity: a band the face cannot be built for in bounded time, and an exponent that overflows,
are refused when the fault is made, with the reason (before any spline is built)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoist_mj.errors import ParameterError
from hoist_mj.model.faults import RandomIrregularity


def test_a_shortest_wavelength_too_short_for_the_stretch_is_refused_at_once():
    with pytest.raises(ParameterError, match=r"RandomIrregularity\.wavelength_min = 0\.0001 m is invalid: allowed "
                                             r">= 0\.01 m for this 50 m stretch"):
        RandomIrregularity(wavelength_min=1e-4)  # 50 m of guide: 50 million grid points


@pytest.mark.parametrize("exponent", [400.0, -400.0, math.inf])
def test_an_exponent_outside_the_power_laws_of_guide_and_track_surveys_is_refused(exponent):
    with pytest.raises(ParameterError, match=r"RandomIrregularity\.exponent = .* is invalid: allowed"):
        RandomIrregularity(exponent=exponent)


@pytest.mark.parametrize("exponent", [0.0, 2.0, 10.0])
def test_allowed_exponents_give_the_requested_rms(exponent):
    f = RandomIrregularity(rms=0.002, exponent=exponent)
    amp, _, _ = f.components
    assert np.all(np.isfinite(amp)) and math.sqrt(float(np.sum(amp ** 2)) / 2) == pytest.approx(0.002, rel=1e-12)
