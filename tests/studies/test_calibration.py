"""The calibration's fast path and scoring, each against an independent reference.

The batched analytic loop against ``cosim.run`` on the analytic plant (the
reference loop, one plant at a time); the guide-B shortcut against direct runs
with the step on guide B; the shortened Fig 8 runs against full runs; the
window metrics against a signal with known values; the residuals and targets
against Table 5 typed in the paper's numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import controllers
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import loop
from hoist_mj.sim.batch_analytic import run_batch
from hoist_mj.studies import calibration as C
from hoist_mj.studies.metrics import impact_peak


@pytest.fixture(scope="module")
def configs():
    """Two different plants on a 3 s run (both impacts and 1.6 s of the window): one asymmetric, one on guide B."""
    base = with_overrides(default_config(), {"scenario.duration": 3.0})
    a = with_overrides(base, {"hoist.l_h1": 3.4, "hoist.l_h2": 4.6, "hoist.c_s": 6000.0, "hoist.k_r": 4.0e5})
    b = with_overrides(base, {"hoist.m": 15000.0, "hoist.m_r": 90.0, "fault.side": "B"})
    return [a, b]


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["none", "fuzzy_skyhook", "pid", "clipped_optimal", "active_skyhook"])
def test_batch_equals_the_reference_loop(configs, controller):
    # Each member runs on the compiled engine's own parts, as cosim.run does on the analytic
    # plant: equal to the bit.  And the Python engine (the reference loop, numpy's products):
    # round-off only, amplified a little by the controllers' switching (the PID's
    # inverse-model branch choice): 1e-9 of the peak acceleration.
    batch = run_batch(configs, controller)
    for b, cfg in enumerate(configs):
        same = loop.run(cfg, controller, plant_kind="analytic")
        assert same.meta["engine"] == "compiled"
        np.testing.assert_array_equal(batch.acc[b], same["acc"])
        np.testing.assert_array_equal(batch.x_c[b], same["x_c"])
        assert batch.min_roller_force[b] == np.min(same["roller_force"])
        ref = loop.run(cfg, controller, plant_kind="analytic", engine="python")
        scale = np.max(np.abs(ref["acc"]))
        assert np.max(np.abs(batch.acc[b] - ref["acc"])) <= 1e-9 * scale
        np.testing.assert_allclose(batch.v_c[b], ref["v_c"], rtol=0, atol=1e-9 * np.max(np.abs(ref["v_c"])))
        assert batch.min_roller_force[b] == pytest.approx(np.min(ref["roller_force"]), rel=1e-9)


def _each_alone(configs, controller="fuzzy_skyhook"):
    return [loop.run(c, controller, plant_kind="analytic")["acc"] for c in configs]


def test_batch_members_differing_only_in_a_second_fault_see_their_own_guides():
    # The guide excitation is shared between members that see the same one: it must be keyed on
    # every fault, not the first alone (a bump on guide B after the step changes only the second).
    import dataclasses

    from hoist_mj.model.faults import Bump
    from hoist_mj.model.params import check_config

    one = with_overrides(default_config(), {"scenario.duration": 2.0})
    faults = (one.fault, Bump(side="B", position=one.fault.position + 4.0, height=0.01))
    two = one._replace(faults=faults, scenario=dataclasses.replace(one.scenario, faults=faults))
    check_config(two)
    batch = run_batch([one, two], "fuzzy_skyhook")
    alone = _each_alone([one, two])
    assert not np.array_equal(alone[0], alone[1])  # the second fault matters
    for b in range(2):
        np.testing.assert_array_equal(batch.acc[b], alone[b])


def test_batch_members_differing_only_in_the_hoisting_cycle_see_their_own_guides():
    base = with_overrides(default_config(), {"scenario.duration": 2.0})
    slow = with_overrides(base, {"scenario.profile": "trapezoid", "scenario.acceleration": 5.0,
                                 "fault.position": 6.0})
    fast = with_overrides(slow, {"scenario.acceleration": 9.0})
    batch = run_batch([slow, fast], "fuzzy_skyhook")
    alone = _each_alone([slow, fast])
    assert not np.array_equal(alone[0], alone[1])
    for b in range(2):
        np.testing.assert_array_equal(batch.acc[b], alone[b])


def test_excitation_key_names_everything_the_excitation_reads():
    from hoist_mj.model.guide import excitation_key, sampled_excitation

    cfg = default_config()
    key = excitation_key(cfg.hoist, cfg.scenario)
    # What the excitation does not read leaves the key (and the excitation) alone ...
    heavier = with_overrides(cfg, {"hoist.m": 15000.0, "hoist.k_s": 7e5})
    assert excitation_key(heavier.hoist, heavier.scenario) == key
    np.testing.assert_array_equal(sampled_excitation(heavier.hoist, heavier.scenario),
                                  sampled_excitation(cfg.hoist, cfg.scenario))
    # ... and everything it reads changes it.
    for over in ({"hoist.l_h1": 3.0}, {"hoist.roller_radius": 0.16}, {"fault.height": 0.01},
                 {"scenario.speed": 8.0}, {"scenario.profile": "trapezoid"}, {"scenario.start_height": -1.0}):
        other = with_overrides(cfg, over)
        assert excitation_key(other.hoist, other.scenario) != key, over


def test_batch_controller_arguments_reach_the_controller(configs):
    tuned = run_batch(configs[:1], "fuzzy_skyhook", controller_kwargs={"v_gain": 2.0, "vr_gain": 2.0})
    ref = loop.run(configs[0], controllers.make("fuzzy_skyhook", configs[0], v_gain=2.0, vr_gain=2.0),
                    plant_kind="analytic")
    assert np.max(np.abs(tuned.acc[0] - ref["acc"])) <= 1e-9 * np.max(np.abs(ref["acc"]))
    raw = run_batch(configs[:1], "pid", controller_kwargs={"filter_coefficient": None})
    ref = loop.run(configs[0], controllers.make("pid", configs[0], filter_coefficient=None),
                    plant_kind="analytic")
    assert np.max(np.abs(raw.acc[0] - ref["acc"])) <= 1e-9 * np.max(np.abs(ref["acc"]))


@pytest.mark.parametrize("controller", ["none", "fuzzy_skyhook", "pid"])
def test_step_on_guide_b_is_the_mirror_image(configs, controller):
    # The shortcut behind the side choice: swapping the guides mirrors x, so the
    # acceleration is exactly negated (round-off, and the PID's branch choice: 1e-9 of the peak).
    a = configs[0]
    b = with_overrides(a, {"fault.side": "B"})
    acc = run_batch([a, b], controller).acc
    assert np.max(np.abs(acc[0] + acc[1])) <= 1e-9 * np.max(np.abs(acc[0]))


def test_batch_refuses_bad_input(configs):
    with pytest.raises(ValueError, match="controller = 'lqr' is invalid: allowed one of none, passive_off, "):
        run_batch(configs, "lqr")
    with pytest.raises(ValueError, match="configs is empty"):
        run_batch([], "none")
    longer = with_overrides(configs[0], {"scenario.duration": 4.0})
    with pytest.raises(ValueError, match=r"scenario.duration / control_period = 4.0 s / 0.001 s is invalid"):
        run_batch([configs[0], longer], "none")
    with pytest.raises(ValueError, match=r"PIDSemiActive\.discretization = 'tustin'"):
        run_batch(configs, "pid", controller_kwargs={"discretization": "tustin"})


def test_window_metrics_on_a_known_signal():
    cfg = default_config()
    from hoist_mj.model.guide import passage_time

    t = np.arange(8001) * 1e-3
    t0 = passage_time(cfg.hoist, cfg.scenario)
    acc = np.where(t >= t0 + 0.05, np.sin(2 * np.pi * (t - t0)), 0.9)  # a 0.9 plateau for the first 50 ms
    m = C.window_metrics(t, acc, cfg, [0.0, 0.05])
    after = acc[t >= t0 + 0.05 - 1e-12]
    assert m[0.05] == {"rms": pytest.approx(np.sqrt(np.mean(after ** 2)), rel=1e-12),
                       "mean": pytest.approx(np.mean(after), rel=1e-12),
                       "max": pytest.approx(after.max(), rel=1e-12), "min": pytest.approx(after.min(), rel=1e-12)}
    whole = acc[t >= t0 - 1e-12]  # offset 0: the plateau's samples count too
    assert len(whole) == len(after) + 50
    assert m[0.0]["mean"] == pytest.approx(np.mean(whole), rel=1e-12)
    items_a = C.candidate_items(t, {n: acc for n in C.TABLE5_CONTROLLERS}, cfg, [0.05], "A")[0.05]
    items_b = C.candidate_items(t, {n: acc for n in C.TABLE5_CONTROLLERS}, cfg, [0.05], "B")[0.05]
    assert items_b["none"] == {"rms": items_a["none"]["rms"], "mean": -items_a["none"]["mean"],
                               "max": -m[0.05]["min"]}
    assert items_a["reductions"]["pid"] == {"rms": 0.0, "mean": 0.0, "max": 0.0}


def test_fig8_shortened_runs_equal_full_runs():
    # Starting a whole number of ticks later, just before the first contact,
    # samples the same heights along the shaft: the peaks, hence the
    # elasticities, equal the full runs' to round-off (1e-12 absolute on E ~ 1).
    cfg = with_overrides(default_config(), {"hoist.l_h1": 3.5, "hoist.l_h2": 4.5, "hoist.c_s": 5000.0})
    e = C.fig8_elasticities([cfg])[0]
    for name in ("m", "J", "c_s", "speed"):
        key = C.FIG8[name][0]
        section, _, field = key.partition(".")
        p0 = getattr(getattr(cfg, section), field)
        peaks = []
        for f in C.FIG8_FACTORS:
            c = with_overrides(cfg, {key: p0 * f, "scenario.duration": 1.2})
            r = loop.run(c, "none", plant_kind="analytic")
            peaks.append(impact_peak(r.t, r["acc"], c))
        ref = math.log(peaks[1] / peaks[0]) / math.log(C.FIG8_FACTORS[1] / C.FIG8_FACTORS[0])
        assert e[name] == pytest.approx(ref, abs=1e-12)


def _paper_items():
    from hoist_mj.studies.metrics import PAPER_TABLE5

    items = {n: dict(PAPER_TABLE5[n]) for n in C.TABLE5_CONTROLLERS}
    base = PAPER_TABLE5["none"]
    items["reductions"] = {n: {k: 100 * (abs(base[k]) - abs(PAPER_TABLE5[n][k])) / abs(base[k])
                               for k in ("rms", "mean", "max")} for n in C.TABLE5_CONTROLLERS[1:]}
    return items


PAPER_LIKE_E = {"m": -1.2, "J": 0.05, "m_r": 0.05, "k_r": 0.5, "c_r": 0.05, "k_s": 0.3, "c_s": 0.05,
                "step_height": 1.0, "speed": 0.05}


def test_residuals_vanish_on_the_papers_own_numbers():
    items = _paper_items()
    r = C.residuals(items, PAPER_LIKE_E)
    assert C.objective(r) == pytest.approx(0.0, abs=1e-20)
    met = C.targets_met(items, PAPER_LIKE_E)
    assert all(met.values()) and len(met) == 9 + 4 + 9 + 1  # Table 5, reductions, Fig 8 signs, ranking


def test_residuals_scale_to_one_at_each_targets_edge():
    items = _paper_items()
    items["fuzzy_skyhook"]["rms"] *= 1.1
    items["pid"]["mean"] += 0.01
    items["reductions"]["pid"]["max"] += 5.0
    r = C.residuals(items, PAPER_LIKE_E)
    assert r["fuzzy_skyhook.rms"] == pytest.approx(math.log(1.1) / math.log(1.1))
    assert r["pid.mean"] == pytest.approx(1.0)
    assert r["pid.max_reduction"] == pytest.approx(1.0)
    items["none"]["mean"] = 0.002  # the wrong sign
    e = dict(PAPER_LIKE_E, c_s=-0.04, step_height=1.3)  # a wrong sign, and the step above the mass
    r = C.residuals(items, e)
    met = C.targets_met(items, e)
    assert r["none.mean_sign"] == pytest.approx((C.SIGN_MARGIN + 0.002) / C.SIGN_SCALE)
    assert r["fig8.sign.c_s"] == pytest.approx((C.ELASTICITY_MARGIN + 0.04) / C.ELASTICITY_SCALE)
    assert not met["none.mean"] and not met["fig8.sign.c_s"] and not met["fig8.rank"]
    assert r["fig8.rank.m_over_step"] > 1


def test_preload_penalty_only_beyond_the_admissible_preload():
    items = _paper_items()
    assert C.residuals(items, PAPER_LIKE_E, unloading=7000.0)["contact.preload"] == 0.0  # 8.75 kN suffices
    r = C.residuals(items, PAPER_LIKE_E, unloading=10_000.0)  # needs 12.5 kN
    assert r["contact.preload"] == pytest.approx((12_500.0 - C.PRELOAD_MAX) / C.PRELOAD_SCALE)
    assert C.required_preload(100.0) == C.PRELOAD_MIN


def test_candidate_config_keeps_the_shoe_span_and_ties_j_to_m():
    base = default_config()
    cfg = C.candidate_config(base, {"m": 12000.0, "j_per_m": 6.0, "l_h1": 3.5, "k_r": 3e5})
    assert cfg.hoist.J == pytest.approx(72000.0)
    assert cfg.hoist.l_h1 + cfg.hoist.l_h2 == pytest.approx(base.hoist.l_h1 + base.hoist.l_h2)
    assert C.hoist_values(cfg)["j_per_m"] == pytest.approx(6.0)
    with pytest.raises(ValueError, match=r"HoistParams\.k_r = -1.0 N/m is invalid"):
        C.candidate_config(base, {"k_r": -1.0})
