"""The physics the diagnosis rests on (docs/diagnosis.md §1), checked on the MuJoCo prototype, and the channels
checked against the true roller paths.

Derived from the model: the container moves with the common shift of the two faces (the centreline); the
buffers see the gap between them (the narrowing); so a bump into guide A's rollers and a dip of the same
size away from guide B's give the container the same ride, and differ only in the strokes.
"""

import numpy as np
import pytest

from hoist_mj.model.config_io import config_from_dict, config_to_dict
from hoist_mj.model.guide import shoe_excitation
from hoist_mj.model.record import record_from_run
from hoist_mj.sim import loop
from hoist_mj.studies.diagnosis.channels import LEVEL_SHOES, build_channels, effective_currents, smooth
from hoist_mj.studies.diagnosis.scale import estimate_scale

H = 0.005


def _bump(side, height, position=8.0):
    return {"kind": "bump", "side": side, "position": position, "height": height, "length": 0.5}


def _run(faults, controller="none", duration=3.0, **scenario):
    cfg = config_from_dict({"scenario": {"speed": 9.0, "duration": duration, **scenario}, "faults": faults})
    res = loop.run(cfg, controller)
    rec = record_from_run(res, cfg)
    return cfg, res, rec, build_channels(rec, cfg.hoist, cfg.scenario.damper, rec.position)


def _nrmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(a ** 2)))


@pytest.fixture(scope="module", params=["none", "passive_on"])
def four_faces(request):
    c = request.param
    return {"A bump": _run([_bump("A", H)], c), "B dip": _run([_bump("B", -H)], c),
            "shift": _run([_bump("A", H), _bump("B", -H)], c), "narrow": _run([_bump("A", H), _bump("B", H)], c)}


def test_a_bump_on_a_and_a_dip_on_b_ride_alike(four_faces):
    """Prototype: the container's accelerations agree to 6 % NRMSE (3 % measured without damper, 3.5-5 % at
    1 A: the unilateral contact and the damper's stroke term are the only asymmetries)."""
    a, b = four_faces["A bump"][2], four_faces["B dip"][2]
    assert _nrmse(a.acc_top, b.acc_top) < 0.06
    assert _nrmse(a.acc_bottom, b.acc_bottom) < 0.06


def test_the_strokes_tell_them_apart(four_faces):
    """...while the narrowing (strokes) has opposite signs, within 6 % of the 5 mm (the channels' 4 ms
    smoothing rounds the 0.5 m bump's crest by ~4 % at 9 m/s)."""
    na = four_faces["A bump"][3].narrowing("top")
    nb = four_faces["B dip"][3].narrowing("top")
    assert na.max() == pytest.approx(H, rel=0.06)
    assert nb.min() == pytest.approx(-H, rel=0.06)


def test_the_container_sees_the_shift_the_buffers_the_gap(four_faces):
    """A common shift of both faces (A +5, B -5 mm) leaves the narrowing flat (2.5 % of 5 mm measured) and
    doubles the ride; a pure narrowing (both +5 mm) gives the container nothing (the prototype is exactly
    symmetric: ~1e-9 m/s^2) and the buffers 10 mm."""
    shift, narrow, single = four_faces["shift"], four_faces["narrow"], four_faces["A bump"]
    assert np.abs(shift[3].narrowing("top")).max() < 0.05 * H
    rms = {k: float(np.sqrt(np.mean(v[2].acc_top ** 2))) for k, v in (("shift", shift), ("narrow", narrow),
                                                                       ("single", single))}
    assert rms["shift"] == pytest.approx(2 * rms["single"], rel=0.1)
    assert rms["narrow"] < 1e-3 * rms["single"]
    assert narrow[3].narrowing("top").max() == pytest.approx(2 * H, rel=0.06)


@pytest.mark.parametrize("controller, bound", [("none", 40e-6), ("passive_on", 100e-6)])
def test_channels_follow_the_true_roller_paths_on_the_prototype(controller, bound):
    """With ideal sensors and the true plant, each level's narrowing is the true roller paths' sum through
    the channels' Gaussian: to 16 um RMS measured without damper (the prototype's rim and contact at the
    step's edge, which the shoe equation lacks), 50 um with the damper at 1 A (its friction-like force
    across the edge's impact, computed from smoothed strokes).  The centreline too, once the twice
    integrated accelerometer's slow part is removed (a 1 s Gaussian), away from the record's ends: to
    6-60 um measured (the accelerometer's bias is read as the mean acceleration, off by the container's
    final lateral velocity over the duration; the estimator fits a baseline per window for it)."""
    faults = [{"kind": "step", "side": "A", "position": 8.0, "height": 0.008}, _bump("B", 0.006, 16.0),
              {"kind": "ramp", "side": "B", "position": 24.0, "height": -0.005, "length": 1.0}]
    cfg, res, rec, ch = _run(faults, controller, duration=6.0)
    rho = shoe_excitation(rec.time, cfg.hoist, cfg.scenario)[0] * np.array([1.0, -1.0, 1.0, -1.0])
    middle = (rec.time > 1.5) & (rec.time < rec.time[-1] - 1.5)
    for level, (ia, ib) in LEVEL_SHOES.items():
        n_true = smooth(rho[:, ia] + rho[:, ib], ch.sigma)
        c_true = smooth(0.5 * (rho[:, ia] - rho[:, ib]), ch.sigma)
        assert np.sqrt(np.mean((ch.narrowing(level) - n_true) ** 2)) < bound
        err = ch.centreline(level) - c_true
        err -= smooth(err, 1.0 / rec.dt)
        assert np.sqrt(np.mean(err[middle] ** 2)) < 100e-6


def test_the_tyre_stiffness_is_read_from_the_two_levels_agreement():
    """Prototype with k_r 10 % below what the diagnosis assumes: the scale k_r(assumed)/k_r(true) is read
    within 3 % (1/0.9 = 1.111; the validation shafts read it within 0.1-4 %), with no fault model."""
    faults = [{"kind": "step", "side": "A", "position": 10.0, "height": 0.010},
              _bump("B", 0.008, 40.0), {"kind": "bend", "side": "A", "position": 70.0, "amplitude": 0.008,
                                        "length": 4.0}]
    nominal = config_from_dict({"scenario": {"speed": 9.0, "duration": 11.0}, "faults": faults})
    d = config_to_dict(nominal)
    d["hoist"]["k_r"] *= 0.9
    true = config_from_dict(d)
    rec = record_from_run(loop.run(true, "none"), true)
    ch = build_channels(rec, nominal.hoist, nominal.scenario.damper, rec.position)
    got = estimate_scale(ch)
    assert got["used"] and got["r"] == pytest.approx(1 / 0.9, rel=0.03)


def test_effective_currents_follow_the_damper_lag():
    """The lag as one linear filter equals the loop's DamperLag stepped tick by tick."""
    from hoist_mj.model.damper_dynamics import DamperDynamicsParams, DamperLag

    rng = np.random.default_rng(0)
    cmd = rng.uniform(0, 1, (500, 4))
    lag = DamperDynamicsParams.realistic()
    ref = DamperLag(lag, 0.001)
    np.testing.assert_allclose(effective_currents(cmd, lag, 0.001), [ref.step(c) for c in cmd], atol=1e-12)
    slow_down = DamperDynamicsParams(0.01, 0.03)
    ref = DamperLag(slow_down, 0.001)
    np.testing.assert_allclose(effective_currents(cmd, slow_down, 0.001), [ref.step(c) for c in cmd], atol=1e-12)
