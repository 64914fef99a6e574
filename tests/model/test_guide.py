"""Guide-fault excitation: the roller-centre envelope over a step (docs/paper.md §3)."""

import math

import numpy as np
import pytest

from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.model.guide import envelope_extent, first_contact_time, passage_time, roller_path, shoe_excitation
from hoist_mj.model.params import GuideFault


@pytest.mark.slow
@pytest.mark.parametrize("h", [0.02, -0.02, 0.005])
def test_roller_centre_stays_radius_away_from_the_face(h):
    """Closed-form arc against brute force: distance from the roller centre to the
    step-shaped face (its two flats and its corner) is the radius everywhere."""
    R = 0.15
    fault = GuideFault(height=h, position=8.5)
    z = np.linspace(8.0, 9.0, 20001)
    y, _ = roller_path(z, fault, R)
    # Face: y = 0 below the step, y = h above; centre sits at face + R... measured
    # as the displacement into the roller, so the centre line is y_c = R - (clearance).
    # Brute force: centre displacement = max over face points of (face(zf) - (R - sqrt(R^2 - (z-zf)^2))).
    zf = np.linspace(8.5 - R, 8.5 + R, 6001)
    face = np.where(zf >= 8.5, h, 0.0)
    # The corner itself carries both levels (the vertical riser of the step).
    zf, face = np.append(zf, [8.5, 8.5]), np.append(face, [0.0, h])
    best = np.full_like(z, -np.inf)
    for zz, ff in zip(zf, face):
        dz = np.abs(z - zz)
        ok = dz <= R
        cand = np.where(ok, ff - (R - np.sqrt(np.clip(R * R - dz * dz, 0, None))), -np.inf)
        best = np.maximum(best, cand)
    # Outside the face sample window the far flats decide.
    best = np.maximum(best, np.where(z >= 8.5 + R, h, -np.inf))
    best = np.maximum(best, np.where(z <= 8.5 - R, 0.0, -np.inf))
    # Face sampled every 0.05 mm: the corner is found to R(1-cos(dz/R)) ~ 1e-8 m.
    np.testing.assert_allclose(y, best, atol=2e-6)


def test_envelope_extent_and_slope():
    R, h = 0.15, 0.02
    lo, hi = envelope_extent(GuideFault(height=h, position=8.5), R)
    assert hi == pytest.approx(8.5) and hi - lo == pytest.approx(math.sqrt(2 * R * h - h * h))
    z = np.linspace(8.3, 8.7, 4001)
    y, dy = roller_path(z, GuideFault(height=h, position=8.5), R)
    # Away from the two kinks (arc start, arc top) the slope is the derivative of the path.
    smooth = (np.abs(z - lo) > 1e-3) & (np.abs(z - hi) > 1e-3)
    np.testing.assert_allclose(np.gradient(y, z)[smooth], dy[smooth], atol=1e-3)


def test_upper_shoes_meet_the_fault_first_and_only_side_a_is_excited():
    cfg = default_config()
    t = np.arange(0, 3, 1e-3)
    x_r, xd_r = shoe_excitation(t, cfg.hoist, cfg.scenario)
    assert np.all(x_r[:, [1, 3]] == 0)
    first = [t[np.argmax(np.abs(x_r[:, i]) > 0)] for i in (0, 2)]
    lag = (cfg.hoist.l_h1 + cfg.hoist.l_h2) / cfg.scenario.speed
    assert first[0] - first[1] == pytest.approx(lag, abs=2e-3)
    assert x_r[-1, 0] == pytest.approx(cfg.fault.height)  # +x for side A, into the roller
    assert first_contact_time(cfg.hoist, cfg.scenario) == pytest.approx(first[1], abs=1e-3)
    assert passage_time(cfg.hoist, cfg.scenario) > first[0]
    b = with_overrides(cfg, {"fault.side": "B"})
    xb, _ = shoe_excitation(t, b.hoist, b.scenario)
    assert np.all(xb[:, [0, 2]] == 0) and xb[-1, 1] == pytest.approx(-cfg.fault.height)
