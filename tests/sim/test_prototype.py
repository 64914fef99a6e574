"""The MuJoCo prototype: model hygiene, contact law, equilibrium, momentum,
event detection, refusals, and the cross-check against the analytic model."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from plants import one_row_config  # written for the one-row plant (tests/plants.py)

from hoist_mj.model.config_io import with_overrides
from hoist_mj.sim import analytic, prototype, prototype_model
from hoist_mj.sim.contact import RIM_BOUNCE_MAX_S
from hoist_mj.studies import validate

SHORT = {"scenario.duration": 4.0}  # all shoes pass the fault by 1.39 s; 2.6 s of free response


@pytest.fixture(scope="module")
def cfg():
    return one_row_config()


@pytest.fixture(scope="module")
def short_runs(cfg):
    c = with_overrides(cfg, SHORT)
    return c, analytic.simulate(c), prototype.simulate(c)


def _named(model: mujoco.MjModel):
    kinds = {"body": model.nbody, "joint": model.njnt, "geom": model.ngeom, "site": model.nsite,
             "actuator": model.nu, "sensor": model.nsensor}
    for kind, n in kinds.items():
        for i in range(1 if kind == "body" else 0, n):  # body 0 is the world
            yield kind, i, getattr(model, kind)(i).name


@pytest.mark.parametrize("scene", [False, True])
def test_model_compiles_and_everything_is_named(cfg, scene):
    model = prototype_model.build_model(cfg, scene=scene)
    unnamed = [(k, i) for k, i, name in _named(model) if not name]
    assert not unnamed
    assert model.key("rest").id == 0


@pytest.mark.slow
def test_default_run_is_clean_and_deterministic(cfg):
    a = prototype.simulate(cfg)
    b = prototype.simulate(cfg)
    assert a.meta["mujoco_warnings"] == {} and a.meta["ok"]
    for name in a.signals:
        assert np.array_equal(a[name], b[name]), name


def test_rest_keyframe_is_equilibrium(cfg):
    p = prototype.Prototype(cfg)
    # 1e-3 m/s^2 on the 1 kg rim is 1 mN against a 4 kN preload (float rounding
    # of the contact distance); the container and shoes are balanced exactly.
    assert np.max(np.abs(p.data.qacc)) < 1e-3
    r = p.read()
    np.testing.assert_allclose(r.roller_force, cfg.hoist.preload, rtol=1e-6)
    assert r.acc == pytest.approx(0.0, abs=1e-9)


def _clamped(cfg, **hoist):
    """A prototype whose container is held (by a huge inertia) and not hoisted.

    1e9 kg moves ~1e-5 m in 3 s under the test forces (0.2 % of the shoe's
    travel); 1e12 already costs the solver its precision.
    """
    c = cfg._replace(hoist=dataclasses.replace(cfg.hoist, **hoist)) if hoist else cfg
    p = prototype.Prototype(c)
    m, d = p.model, p.data
    body = m.body("container").id
    m.body_mass[body] = 1e9
    m.body_inertia[body] = 1e10
    d.qvel[:] = 0.0
    d.ctrl[m.actuator("hoist_drive").id] = 0.0
    mujoco.mj_forward(m, d)
    return c, p


def test_static_push_gives_penetration_F_over_k_r(cfg):
    """Roller penetration under a static push is dF/k_r within 2 %."""
    c, p = _clamped(cfg)
    m, d = p.model, p.data
    shoe = m.body("shoe_1").id
    F = 2000.0
    d.xfrc_applied[shoe, 0] = -F  # towards guide A (at -x)
    for _ in range(6000):  # 3 s: the 9 Hz shoe mode (zeta 0.3) has long settled
        mujoco.mj_step(m, d)
    r = p.read()
    dF = r.roller_force[0] - c.hoist.preload
    penetration = -r.shoe_x[0]
    assert penetration == pytest.approx(dF / c.hoist.k_r, rel=0.02)
    # Force split between tyre and buffer (springs in parallel on the shoe).
    assert dF == pytest.approx(F * c.hoist.k_r / (c.hoist.k_r + c.hoist.k_s), rel=0.02)


def test_free_decay_reproduces_k_r_and_c_r(cfg):
    """Shoe on its tyre alone (buffer ~0): frequency and decay give k_r and c_r.

    Exact 1-DOF solution of m_s x'' + c_r x' + k_r x = 0, m_s = m_r - roller_mass;
    tolerances 1 % on k_r and 5 % on c_r (log decrement over 3 cycles at zeta 0.08,
    sampled at 0.5 ms).
    """
    c, p = _clamped(cfg, k_s=1e-3, c_s=1e-3)
    m, d = p.model, p.data
    h = c.hoist
    x0 = 0.005
    d.qpos[m.joint("shoe_1").qposadr[0]] = -x0  # shoe pulled towards the container
    d.qpos[m.joint("tyre_1").qposadr[0]] = x0   # rim stays on the guide
    mujoco.mj_forward(m, d)
    site = m.site("shoe_1").id
    x_rest = p.rest_shoe_x[0]
    xs = []
    for _ in range(4000):
        mujoco.mj_step(m, d)
        xs.append(d.site_xpos[site, 0] - x_rest)
    xs = np.array(xs)
    dt = m.opt.timestep
    peaks = [i for i in range(1, len(xs) - 1) if xs[i] > xs[i - 1] and xs[i] >= xs[i + 1] and xs[i] > 0]
    period = (peaks[3] - peaks[0]) * dt / 3
    sigma = np.log(xs[peaks[0]] / xs[peaks[3]]) / (peaks[3] - peaks[0]) / dt
    m_s = h.m_r - h.roller_mass
    k_est = m_s * ((2 * np.pi / period) ** 2 + sigma ** 2)
    c_est = 2 * m_s * sigma
    assert k_est == pytest.approx(h.k_r, rel=0.01)
    assert c_est == pytest.approx(h.c_r, rel=0.05)


def test_dampers_are_equal_and_opposite_pairs(cfg):
    """Damper forces only: lateral momentum of the free system stays zero."""
    p = prototype.Prototype(cfg)
    m, d = p.model, p.data
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    d.qvel[:] = 0.0
    d.ctrl[m.actuator("hoist_drive").id] = 0.0
    p.set_damper_forces(np.array([300.0, -120.0, 50.0, 800.0]))
    for _ in range(200):
        p.advance()
    moving = [m.body(n).id for n in ("container", "shoe_1", "shoe_2", "shoe_3", "shoe_4",
                                     "roller_1", "roller_2", "roller_3", "roller_4")]
    # Linear momentum from each body's centre-of-mass velocity (lab x).
    mom = 0.0
    for b in moving:
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
        mom += m.body_mass[b] * vel[3]
    shoe_speed = abs(p.read().shoe_v).max()
    assert shoe_speed > 1e-3  # the forces did something
    assert abs(mom) < 1e-9 * m.body_mass[moving].sum() * shoe_speed
    # f > 0 pushes shoe 1 (side A, at -x) away from the container: towards -x.
    assert p.read().deflection[0] < 0


@pytest.mark.slow
def test_generic_plant_loop_matches_fast_path(cfg, short_runs):
    c, _, fast = short_runs
    slow = prototype.simulate(c, damper_forces=lambda r: np.zeros(4))
    for name in ("x_c", "acc", "roller_force", "deflection"):
        np.testing.assert_allclose(slow[name], fast[name], rtol=0, atol=1e-12)


#: Largest |prototype - analytic| as a fraction of the analytic peak, per read-out.
#: Container translation 3 %; pitch 5 %: only pitch feels the moment of the step's
#: vertical drag (~4.5 kN at a ~1 m lever arm for ~10 ms, not in the linear model);
#: shoe rates 8 %: at the envelope's slope break the rim is kicked sideways at
#: ~4.6 m/s within ~1 ms where the linear model's x_ri jumps in velocity.
READING_TOLERANCE = {
    "x_c": 0.03, "v_c": 0.03, "acc": 0.03, "shoe_x": 0.03, "deflection": 0.03, "guide_x": 1e-12,
    "theta": 0.05, "omega": 0.05, "container_v_at_shoe": 0.05,
    "shoe_v": 0.08, "deflection_rate": 0.08,
}


def test_readings_follow_analytic_sign_conventions(short_runs):
    """Same signs and sizes as the analytic model for every read-out."""
    c, an, pr = short_runs
    for name, tol in READING_TOLERANCE.items():
        scale = np.max(np.abs(an[name]))
        err = np.max(np.abs(an[name] - pr[name]))
        assert err <= tol * scale, (name, err, scale)
    # The tyre force is the analytic model's roller force (5 % NRMSE about the
    # preload: it is smoothed over the rim contact's ~1 ms at the slope break);
    # the contact force adds the rim's inertia there.
    P = c.hoist.preload
    assert validate.nrmse(pr["tyre_force"] - P, an["roller_force"] - P) < 0.05


# ----------------------------------------------------------- validation
def _check_targets(report):
    for key, lim in validate.TARGETS.items():
        m = report[key]
        assert m["nrmse"] <= lim["nrmse"], (key, m)
        assert abs(m["peak_error"]) <= lim["peak_error"], (key, m)
        assert m["freq_error"] <= lim["freq_error"], (key, m)


def test_validation_targets_short_default(short_runs):
    c, an, pr = short_runs
    report, _, _ = validate.compare(c, an, pr)
    _check_targets(report)
    assert not report["contact_lost"]
    assert report["min_tyre_force_n"] > 0


USER_SCENARIOS = {
    "heavier_faster": {"hoist.m": 15000.0, "hoist.J": 82800.0, "scenario.speed": 12.0},
    "smaller_step": {"fault.height": 0.01},
    "larger_step": {"fault.height": 0.03},
    "finer_physics_step": {"scenario.physics_timestep": 0.0001},
    "coarse_physics_step": {"scenario.physics_timestep": 0.001},
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(USER_SCENARIOS))
def test_validation_targets_user_scenarios(cfg, name):
    c = with_overrides(cfg, {**SHORT, **USER_SCENARIOS[name]})
    report, _, _ = validate.compare(c)
    _check_targets(report)


@pytest.mark.slow
def test_run_validation_writes_outputs(tmp_path, cfg):
    from hoist_mj.views.validation_figures import write_figures

    c = with_overrides(cfg, {"scenario.duration": 1.6})
    runs: dict = {}
    report = validate.run_validation(c, tmp_path, keep_results=runs)
    write_figures(report, runs["analytic"], runs["prototype"], tmp_path)
    for f in ("displacement.png", "acceleration.png", "validation.json"):
        assert (tmp_path / f).stat().st_size > 0
    for key in ("displacement", "acceleration"):
        assert {"nrmse", "peak_error", "freq_analytic_hz", "freq_prototype_hz"} <= set(report[key])
    assert {"contact_lost", "min_roller_force_n"} <= set(report)


def test_dominant_frequency_is_finer_than_a_bin():
    dt, f = 1e-3, 1.2345
    t = np.arange(0, 6.0, dt)
    x = np.exp(-0.1 * t) * np.sin(2 * np.pi * f * t)
    assert validate.dominant_frequency(x, dt) == pytest.approx(f, rel=1e-3)  # bin is 0.167 Hz = 13 %


# --------------------------------------------------------------- events
def test_contact_loss_is_detected_with_when_which_how_long(cfg):
    """A light preload lets a roller lift; the linear model's (bilateral) roller
    force going negative is the independent witness of when."""
    c = with_overrides(cfg, {"hoist.preload": 300.0, "scenario.duration": 2.0})
    res = prototype.simulate(c)
    an = analytic.simulate(c)
    ev = res.meta["events"]
    assert ev["contact_lost"] and ev["min_roller_force_n"] == 0.0
    # Rim bounces (a tick or two after the envelope's slope break) are listed apart.
    first = ev["contact_losses"][0]
    assert first["duration_s"] > RIM_BOUNCE_MAX_S
    shoe_an, t_an = None, np.inf
    for j in range(4):
        neg = np.flatnonzero(an["roller_force"][:, j] < 0)
        if neg.size and an.t[neg[0]] < t_an:
            shoe_an, t_an = j + 1, an.t[neg[0]]
    assert first["shoe"] == shoe_an
    assert first["start_s"] == pytest.approx(t_an, abs=0.01)


def test_non_finite_state_raises(cfg):
    p = prototype.Prototype(cfg)
    p.data.qvel[p.model.joint("x_c").dofadr[0]] = np.nan
    with pytest.raises(prototype.PrototypeDiverged, match="BADQ"):
        p.advance()


def test_runaway_state_raises(cfg):
    p = prototype.Prototype(cfg)
    p.data.qpos[p.model.joint("x_c").qposadr[0]] = 0.5
    with pytest.raises(prototype.PrototypeDiverged, match="clearance"):
        p.advance()


# ------------------------------------------------------------- refusals
@pytest.mark.parametrize("overrides, match", [
    ({"fault.height": 0.16, "hoist.shoe_travel": 0.2}, "roller_radius"),
    ({"hoist.roller_radius": -0.1}, "roller_radius"),
    ({"hoist.guide_span": 1.6}, "guide_span"),
    ({"hoist.preload": 2.0e4}, "preload"),
    ({"scenario.physics_timestep": 0.004, "scenario.control_period": 0.004}, "physics_timestep"),
    ({"hoist.roller_mass": 41.9}, "roller_mass"),
])
def test_impossible_geometry_is_refused(cfg, overrides, match):
    with pytest.raises(ValueError, match=match):
        prototype.Prototype(with_overrides(cfg, overrides))
