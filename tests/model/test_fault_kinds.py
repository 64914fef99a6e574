"""Every fault kind on both models: validation targets, the guide window, chord convergence, the hoisting cycle."""

from pathlib import Path

import numpy as np
import pytest

from hoist_mj.model.config_io import config_from_dict, load_config, with_overrides
from hoist_mj.model.motion import HoistCycle
from hoist_mj.sim import analytic, guide_faces, prototype
from hoist_mj.sim.plant import open_loop
from hoist_mj.studies.validate import compare

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "faults"
MEETS = ["step", "bump", "bend", "ramp", "random", "profile", "multi_trapezoid"]


@pytest.mark.parametrize("name", [n if n == "step" else pytest.param(n, marks=pytest.mark.slow) for n in MEETS])
def test_prototype_meets_the_validation_targets_on_every_kind(name):
    """The targets of ``validate`` (NRMSE 2 % / 5 %, frequency 1 %, first-impact peak 10 %) on each
    shipped example, the multi-fault trapezoid cycle included."""
    report, _, _ = compare(load_config(EXAMPLES / f"{name}.toml"))
    assert report["pass"], {k: report[k] for k in ("displacement", "acceleration")}
    assert not report["warnings"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="a 40 mm open joint: the roller's rim is thrown across a 4 ms dip with a "
                   "kink at its bottom, which the linear model (no rim mass) cannot follow; measured NRMSE "
                   "10.9 % / 16.0 % (models/VALIDATION.md)")
def test_gap_meets_the_validation_targets():
    report, _, _ = compare(load_config(EXAMPLES / "gap.toml"))
    assert report["pass"]


def _run(cfg, **kw):
    plant = prototype.Prototype(cfg, **kw)
    return plant, open_loop(plant, cfg)


def test_window_equals_the_fixed_build_of_a_piecewise_flat_face(monkeypatch):
    """Steps and a gap on guide A: the same boxes fixed or moved in a window give the same run
    (tolerance 1e-9 m/s^2: only the order of the contacts may differ)."""
    cfg = config_from_dict({"scenario": {"duration": 3.0}, "faults": [
        {"kind": "step", "height": 0.01}, {"kind": "gap", "position": 12.0, "width": 0.05},
        {"kind": "step", "position": 16.0, "height": -0.01}, {"kind": "step", "position": 14.0, "height": 0.005,
                                                              "side": "B"}]})
    fixed_plant, fixed = _run(cfg)
    assert fixed_plant.guide_window is None
    monkeypatch.setattr(guide_faces, "MAX_FIXED_CHORDS", 0)
    window_plant, window = _run(cfg)
    assert window_plant.guide_window is not None
    np.testing.assert_allclose(window["acc"], fixed["acc"], atol=1e-9)
    np.testing.assert_allclose(window["roller_force"], fixed["roller_force"], atol=1e-6)


@pytest.mark.slow
def test_curved_face_converges_with_the_control_period_without_rim_bounces():
    """A 5 m, 8 mm bend at 9 m/s: the window rebuilds its boxes every control tick, so the run converges
    as the tick shrinks; at 1 ms the acceleration RMS is within 0.1 % of the run at 0.5 ms (measured
    0.03 %), and no roller leaves its guide (the analytic model says it never does)."""
    cfg = with_overrides(load_config(EXAMPLES / "bend.toml"), {"scenario.duration": 4.0})
    rms = {}
    for tick in (0.001, 0.0005):
        c = with_overrides(cfg, {"scenario.control_period": tick, "scenario.physics_timestep": tick / 2})
        plant, sig = _run(c)
        rms[tick] = float(np.sqrt(np.mean(sig["acc"] ** 2)))
        ev = plant.events(sig)
        assert not ev.brief_losses and not ev.contact_losses
    assert rms[0.001] == pytest.approx(rms[0.0005], rel=1e-3)


@pytest.mark.slow
def test_trapezoid_drive_tracks_the_cycle_from_rest():
    """The hoist drive follows the position-time law both models use to within 1 mm."""
    cfg = load_config(EXAMPLES / "multi_trapezoid.toml")
    plant = prototype.Prototype(cfg)
    plant.reset()
    assert plant.data.qvel[0] == 0.0
    cycle = HoistCycle(cfg.scenario)
    err = 0.0
    for _ in range(cfg.scenario.n_ticks):
        plant.read()
        plant.set_damper_forces(np.zeros(4))
        plant.advance()
        err = max(err, abs(plant.data.qpos[0] - float(cycle.height(plant.time))))
    assert err < 1e-3


@pytest.mark.slow
def test_random_guide_runs_are_deterministic_on_both_models():
    cfg = with_overrides(load_config(EXAMPLES / "random.toml"), {"scenario.duration": 3.0})
    a1, a2 = analytic.simulate(cfg), analytic.simulate(cfg)
    assert np.array_equal(a1["acc"], a2["acc"])
    p1, p2 = _run(cfg)[1], _run(cfg)[1]
    assert np.array_equal(p1["acc"], p2["acc"])
