"""Events of a run: the energy-runaway criterion does not depend on the physics step; warnings name the
event, the shoe and the time."""

from __future__ import annotations

import json

import numpy as np
import pytest
from plants import one_row_config  # written for the one-row plant (tests/plants.py)

from hoist_mj.model.config_io import with_overrides
from hoist_mj.model.guide import shoe_side_signs
from hoist_mj.sim import analytic, loop
from hoist_mj.sim.contact import ContactLoss
from hoist_mj.sim.events import RUNAWAY_ENERGY_FACTOR, Events, event_names, lateral_energy, run_warnings


def test_runaway_flag_and_energy_are_the_same_at_two_physics_steps():
    """A 49 mm step (just under the 50 mm shoe travel) at 0.5 ms and 0.05 ms.

    The response is the same at both steps; so must be the energy and the flag.
    Tolerance 1 %: the motion itself differs by O(h omega) ~ 0.5 % between the
    two steps for the 15 Hz shoe modes at 0.5 ms.  The contact force peaks, on
    which an earlier criterion was built, differ by a factor of several (the rim
    contact's stiffness scales as 1/h^2): asserted, so this test would catch a
    return to them.
    """
    runs = {}
    for h in (5e-4, 5e-5):
        cfg = with_overrides(one_row_config(), {"fault.height": 0.049, "scenario.physics_timestep": h,
                                                "scenario.duration": 2.0})
        runs[h] = loop.run(cfg, "none")
    a, b = (Events.from_dict(r.meta["events"]) for r in runs.values())
    assert a.energy_runaway == b.energy_runaway is False
    assert b.max_lateral_energy_j == pytest.approx(a.max_lateral_energy_j, rel=0.01)
    assert np.max(runs[5e-4]["x_c"]) == pytest.approx(np.max(runs[5e-5]["x_c"]), rel=0.01)
    assert runs[5e-5]["roller_force"].max() > 3 * runs[5e-4]["roller_force"].max()


def test_tyre_energy_from_the_kinematics_matches_the_roller_spring():
    """On the analytic model with (almost) no tyre damping the roller force is preload + k_r * compression:
    an independent witness of the signs in ``lateral_energy``'s tyre term."""
    cfg = with_overrides(one_row_config(), {"hoist.c_r": 1e-9, "scenario.duration": 2.0})
    res = analytic.simulate(cfg)
    h = cfg.hoist
    spring = (res["roller_force"] - h.preload) / h.k_r
    kin = shoe_side_signs() * (res["guide_x"] - res["shoe_x"])
    np.testing.assert_allclose(kin, spring, atol=1e-12)
    sig = dict(res.signals)
    e = lateral_energy(sig, cfg)
    by_force = (0.5 * h.m * sig["v_c"] ** 2 + 0.5 * h.J * sig["omega"] ** 2
                + 0.5 * h.m_r * np.sum(sig["shoe_v"] ** 2, axis=1)
                + 0.5 * h.k_s * np.sum(sig["deflection"] ** 2, axis=1) + 0.5 * h.k_r * np.sum(spring ** 2, axis=1))
    np.testing.assert_allclose(e, by_force, rtol=1e-9)


@pytest.mark.slow
def test_a_controller_pumping_energy_is_a_runaway_with_its_time():
    """Negative damping (a force against the passive damper's sign, 2.5 x c_s) on the linear model grows without
    bound: the flag is raised where the energy crosses the line, and the warning says when."""
    cfg = with_overrides(one_row_config(), {"scenario.duration": 8.0})
    res = analytic.simulate(cfg, damper_forces=lambda r: -2.5 * cfg.hoist.c_s * r.deflection_rate)
    ev = Events.from_dict(res.meta["events"])
    assert ev.energy_runaway
    e = lateral_energy(res.signals, cfg)
    k = int(np.argmax(e > RUNAWAY_ENERGY_FACTOR * ev.fault_energy_scale_j))
    assert ev.energy_runaway_time_s == pytest.approx(res.t[k])
    (line,) = [w for w in ev.warnings() if w.startswith("energy runaway")]
    assert f"t = {res.t[k]:.3f} s" in line
    # The passive run of the same scenario is far from the line.
    calm = Events.from_dict(analytic.simulate(cfg).meta["events"])
    line = RUNAWAY_ENERGY_FACTOR * calm.fault_energy_scale_j
    assert not calm.energy_runaway and calm.max_lateral_energy_j < 0.1 * line


def _events(**kw):
    base = dict(contact_losses=(), brief_losses=(), end_stop_hits=(), energy_runaway=False, min_roller_force_n=10.0,
                min_tyre_force_n=10.0, max_lateral_energy_j=1.0, fault_energy_scale_j=100.0)
    return Events(**{**base, **kw})


def test_warnings_name_event_shoe_and_time_and_skip_rim_bounces():
    ev = _events(contact_losses=(ContactLoss(3, 0.5, 0.53, True), ContactLoss(3, 0.6, 8.0, False),
                                 ContactLoss(1, 1.394, 1.534, True)),
                 brief_losses=(ContactLoss(2, 0.4, 0.401, True),),
                 end_stop_hits=(2,), end_stop_times_s=(0.512,), energy_runaway=True, energy_runaway_time_s=0.7,
                 max_lateral_energy_j=5e4, max_lateral_energy_time_s=0.9)
    w = ev.warnings()
    assert w[0] == "contact lost: shoe 1 off its guide from t = 1.394 s for 0.140 s"
    assert w[1].startswith("contact lost: shoe 3 off its guide from t = 0.500 s for 0.030 s; 2 losses")
    assert "until the end of the run" in w[1]
    assert w[2] == "end stop hit: shoe 2 buffer reached its free stroke (shoe_travel) at t = 0.512 s"
    assert w[3].startswith("energy runaway: ") and "t = 0.700 s" in w[3]
    assert not any("shoe 2 off" in x for x in w)  # a rim bounce is no warning
    assert event_names(w) == ["contact lost", "end stop hit", "energy runaway"]
    assert _events().warnings() == []


def test_events_survive_a_json_round_trip():
    ev = _events(contact_losses=(ContactLoss(3, 0.5, 0.53, True),), end_stop_hits=(1, 4), end_stop_times_s=(0.2, 0.3))
    back = Events.from_dict(json.loads(json.dumps(ev.as_dict())))
    assert back == ev
    assert run_warnings({"events": ev.as_dict(), "mujoco_warnings": {"mjWARN_BADQACC": 2}})[-1] == (
        "MuJoCo warning: mjWARN_BADQACC raised 2 time(s)")
