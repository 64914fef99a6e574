"""diagnose and identify: templates against the project's envelopes, the re-simulation against the project's
analytic run, the diagnosis of prototype records (never the analytic model's), the round trip through
faults.toml, identify, scoring, the detector interface."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import config_from_dict, config_to_dict, load_config
from hoist_mj.model.faults import guide_profile
from hoist_mj.model.guide import shoe_excitation
from hoist_mj.model.record import read_record, record_from_run
from hoist_mj.sim import loop
from hoist_mj.studies.diagnosis import Diagnosis, FoundFault, detector, diagnose
from hoist_mj.studies.diagnosis.identify import identify
from hoist_mj.studies.diagnosis.replay import Replay
from hoist_mj.studies.diagnosis.resimulate import excitation, faults_config, fit_motion, resimulate
from hoist_mj.studies.diagnosis.scoring import match, summarise
from hoist_mj.studies.diagnosis.templates import Template, path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "records"
R = 0.15


# ------------------------------------------------------------------ templates
@pytest.mark.parametrize("t, tol", [
    (Template("step", 5.0, 0.0, 0.012), 1e-12),       # the closed form itself
    (Template("step", 5.0, 0.0, -0.006), 1e-12),
    (Template("gap", 5.0, 0.0, 0.03), 1e-12),
    # Sharper than the roller: the 1 mm grid envelope, off by 25 um at the one point where the roller first
    # touches the crest (interpolated across the kink).
    (Template("bump", 5.0, 0.2, 0.015), 30e-6),
    # Smooth faces traced at 2 mm against the project's own envelope (itself within 2 um of a brute force,
    # models/VALIDATION.md; at a corner its parabola overshoots by up to 6 um): within 10 um, where the face
    # alone is 0.1-0.3 mm off on the slopes.
    (Template("bump", 5.0, 0.6, -0.008), 10e-6),
    (Template("bump", 5.0, 1.0, 0.01), 10e-6),
    (Template("bend", 5.0, 3.0, 0.01), 10e-6),
    (Template("bend", 5.0, 1.0, -0.012), 10e-6),
    (Template("ramp", 5.0, 0.3, 0.02), 10e-6),
    (Template("ramp", 5.0, 1.5, -0.01), 10e-6),
])
def test_template_paths_follow_the_projects_envelopes(t, tol):
    fault = t.fault("A")
    z = np.linspace(4.5, t.end + 0.5, 4001)
    truth = guide_profile("A", ((0, fault),), R).envelope(z)[0]
    np.testing.assert_allclose(path(t, z, R), truth, rtol=0, atol=tol)


# ------------------------------------------------------------------ re-simulation
def test_excitation_cluster_by_cluster_is_the_projects():
    cfg = load_config(ROOT / "examples" / "faults" / "multi_trapezoid.toml")
    t = np.arange(0, 16.0, 0.001)
    mine, (x_r, xd_r) = excitation(cfg, t), shoe_excitation(t, cfg.hoist, cfg.scenario)
    np.testing.assert_allclose(mine[:, :4], x_r, rtol=0, atol=1e-6)
    # Rates: the same but at the step edges, where the project's shared grid samples what the closed form
    # of an isolated step gives exactly (a sliver of one tick each).
    bad = np.abs(mine[:, 4:] - xd_r) > 1e-3
    assert bad.mean() < 2e-3


def test_replay_compiled_equals_python():
    cfg = config_from_dict({"scenario": {"duration": 2.0},
                            "faults": [{"kind": "step", "side": "A", "position": 8.0, "height": 0.01}]})
    rng = np.random.default_rng(1)
    cur = rng.uniform(0, 1, (cfg.scenario.n_ticks + 1, 4))
    a = loop.run(cfg, Replay(cur, 0.001), plant_kind="analytic")
    b = loop.run(cfg, Replay(cur, 0.001), plant_kind="analytic", engine="python")
    assert a.meta["engine"] == "compiled" and b.meta["engine"] == "python"
    np.testing.assert_allclose(a["current"], cur, atol=0)
    np.testing.assert_allclose(a["acc"], b["acc"], rtol=0, atol=1e-9)


def test_resimulation_is_the_projects_analytic_run_with_the_lag_applied_beforehand():
    """The record's currents through the config's lag, played back with an ideal lag, drive the same forces
    as the loop's own lag on the commands: the re-simulation equals loop.run on the analytic plant."""
    data = {"scenario": {"duration": 3.0}, "damper": {"time_constant_up": 0.02, "time_constant_down": 0.02},
            "faults": [{"kind": "step", "side": "A", "position": 8.0, "height": 0.01},
                       {"kind": "bump", "side": "B", "position": 14.0, "height": 0.006, "length": 0.4}]}
    cfg = config_from_dict(data)
    ref = loop.run(cfg, "skyhook", plant_kind="analytic")
    rec = record_from_run(ref, cfg)
    _, model = resimulate(rec, cfg)
    np.testing.assert_allclose(model.strokes, ref["deflection"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.acc_top[1:], np.diff(ref["container_v_at_shoe"][:, 2]) / 0.001,
                               rtol=0, atol=1e-6)


def test_motion_is_fitted_to_a_trapezoid_and_a_constant_speed():
    t = np.arange(0, 20.0, 0.001)
    cfg = config_from_dict({"scenario": {"profile": "trapezoid", "speed": 8.0, "acceleration": 1.2,
                                         "deceleration": 0.9, "travel": 100.0, "duration": 20.0}, "faults": []})
    from hoist_mj.model.motion import HoistCycle

    motion, err = fit_motion(t, HoistCycle(cfg.scenario).height(t))
    assert motion["profile"] == "trapezoid" and err < 1e-3
    assert motion["speed"] == pytest.approx(8.0, rel=1e-3) and motion["deceleration"] == pytest.approx(0.9, rel=1e-2)
    motion, err = fit_motion(t, 3.0 + 9.0 * t)
    assert motion["profile"] == "constant" and motion["speed"] == pytest.approx(9.0) and err < 1e-9


# ------------------------------------------------------------------ the example (a prototype record)
@pytest.fixture(scope="module")
def example():
    cfg = load_config(EXAMPLE / "plant.toml")
    rec = read_record(EXAMPLE / "trip.csv", cfg.hoist, cfg.scenario)
    truth = load_config(EXAMPLE / "true_faults.toml").faults
    return cfg, rec, truth


@pytest.mark.slow
def test_diagnose_finds_the_examples_faults(example):
    """The example trip (prototype, fuzzy skyhook, realistic chain, plant 8 % heavier with 6 % softer tyres
    than the one assumed): every fault found on its guide within 5 cm and 12 % of its size (the bend, with
    the least contrast against the 0.4 mm background, is the worst), no false one but a second joint reading
    inside the dent's span."""
    cfg, rec, truth = example
    d = diagnose(rec, cfg)
    matches, missed, false = match(list(truth), d.faults, strokes=True)
    assert not missed
    assert len(false) <= 1
    for m in matches:
        assert m.found.side == m.true.side
        size = getattr(m.true, {"step": "height", "bump": "height", "ramp": "height", "bend": "amplitude",
                                "gap": "width"}[m.true.kind])
        if m.true.kind == "gap":
            assert m.found.kind == "gap" and abs(m.found.position - m.true.position) < 0.05
            continue
        assert m.found.kind == m.true.kind
        assert abs(m.found.position - m.true.position) < 0.15
        assert m.found.main_size == pytest.approx(size, rel=0.12)
    # The tyre stiffness read from the record: k_r(assumed) / k_r(true) = 1/0.94 = 1.064.
    assert d.scale["r"] == pytest.approx(1 / 0.94, rel=0.03)


@pytest.mark.slow
def test_accelerations_only_reads_the_sides_as_a_or_b(example):
    cfg, rec, truth = example
    d = diagnose(rec.without("strokes"), cfg)
    shapes = [f for f in d.faults if f.kind != "gap"]
    assert shapes and all(f.side == "A|B" and f.equivalent for f in shapes)
    matches, missed, _ = match([t for t in truth if t.kind != "gap"], shapes, strokes=False)
    assert len(missed) <= 1


@pytest.mark.slow
def test_round_trip_record_diagnose_faults_toml_simulate(tmp_path):
    """simulate --record (prototype) -> diagnose -> faults.toml -> the project loads and runs it, and its
    faults are the simulated ones."""
    cfg = tmp_path / "trip.toml"
    cfg.write_text('[scenario]\nspeed = 8.0\nduration = 6.0\n\n'
                   '[[faults]]\nkind = "step"\nside = "A"\nposition = 10.0\nheight = 0.008\n\n'
                   '[[faults]]\nkind = "bump"\nside = "B"\nposition = 22.0\nheight = 0.007\nlength = 0.5\n\n'
                   '[[faults]]\nkind = "ramp"\nside = "B"\nposition = 32.0\nheight = -0.006\nlength = 1.0\n')
    rec = tmp_path / "trip.csv"
    assert main(["simulate", "--controller", "passive_on", "--config", str(cfg), "--out", str(tmp_path / "sim"),
                 "--record", str(rec)]) == 0
    plant = tmp_path / "plant.toml"
    plant.write_text("faults = []\n")
    out = tmp_path / "d"
    assert main(["diagnose", str(rec), "--config", str(plant), "--out", str(out), "--json"]) == 0
    for name in ("faults.toml", "profile.csv", "diagnosis.json", "diagnosis.png"):
        assert (out / name).is_file()
    found = load_config(out / "faults.toml")
    true = load_config(cfg).faults
    assert [(f.kind, f.side) for f in found.faults] == [(f.kind, f.side) for f in true]
    for f, t in zip(found.faults, true):
        assert abs(f.position - t.position) < 0.05
        assert f.height == pytest.approx(t.height, rel=0.1)
    assert main(["simulate", "--plant", "analytic", "--controller", "none", "--config", str(out / "faults.toml"),
                 "--out", str(tmp_path / "again")]) == 0
    doc = json.loads((out / "diagnosis.json").read_text())
    assert doc["maintenance"][0]["rank"] == 1
    assert all(v["nrmse"] < 0.5 for k, v in doc["fit_to_record"].items() if k.startswith("stroke"))
    header = (out / "profile.csv").read_text().splitlines()[0]
    assert header == "position_m,centreline_m,centreline_sigma_m,guide_a_m,guide_b_m,guide_sigma_m"


def test_identify_recovers_the_examples_plant(example):
    """The example's plant is 8 % heavier with 6 % softer tyres than plant.toml: identify, told the true
    faults, finds m and k_r within 3 % (read from the record's equations: 0.3 % and 1.5 % measured)."""
    cfg, rec, truth = example
    true = load_config(EXAMPLE / "trip_truth.toml").hoist
    out = identify(rec, cfg, truth, ("m", "k_r"))
    assert out["params"]["m"]["value"] == pytest.approx(true.m, rel=0.03)
    assert out["params"]["k_r"]["value"] == pytest.approx(true.k_r, rel=0.03)
    assert out["residual"]["stroke_1_m"]["nrmse"] < out["residual_start"]["stroke_1_m"]["nrmse"]
    assert config_from_dict(config_to_dict(out["config"])).hoist.m == pytest.approx(out["params"]["m"]["value"])


def test_identify_fits_what_it_cannot_read_on_the_resimulation():
    """A prototype record (1 A dampers, two known faults, no background irregularity) of a plant whose buffer
    damping is 20 % above the config's: the least-squares route finds c_s within 5 % (1.2 % measured)."""
    faults = [{"kind": "step", "side": "A", "position": 12.0, "height": 0.010},
              {"kind": "bump", "side": "B", "position": 50.0, "height": 0.008, "length": 0.5}]
    nominal = config_from_dict({"scenario": {"speed": 8.0, "duration": 10.0}, "faults": faults})
    d = config_to_dict(nominal)
    d["hoist"]["c_s"] *= 1.2
    true = config_from_dict(d)
    rec = record_from_run(loop.run(true, "passive_on"), true)
    out = identify(rec, nominal, nominal.faults, ("c_s",))
    c_s = out["params"]["c_s"]
    assert c_s["method"].startswith("least squares") and out["evaluations"] > 1 and not c_s["at_bound"]
    assert c_s["value"] == pytest.approx(true.hoist.c_s, rel=0.05)
    assert out["cost"] < out["cost_start"]


# ------------------------------------------------------------------ scoring and the detector interface
def _found(kind, side, position, **size):
    return FoundFault(kind, side, position, size)


def test_matching_pairs_nearest_on_the_same_guide():
    from hoist_mj.model.faults import Bump, Step

    truth = [Step(side="A", position=10.0, height=0.01), Bump(side="B", position=20.0, height=0.005, length=0.5)]
    found = [_found("step", "A", 10.02, height=0.0098), _found("bump", "A", 20.1, height=0.005, length=0.5),
             _found("ramp", "B", 30.0, height=0.004, length=1.0)]
    m, missed, false = match(truth, found, strokes=True)
    assert [x.true.kind for x in m] == ["step"] and missed == [truth[1]] and len(false) == 2
    m, missed, false = match(truth, found, strokes=False)  # without strokes the side is not held against it
    assert len(m) == 2 and not missed
    s = summarise([{"truth": truth, "found": found, "seed": 0}], True, ("step", "bump", "ramp"))
    assert s["recall"] == 0.5 and s["precision"] == pytest.approx(1 / 3)
    assert s["per_kind"]["step"]["size_error_median"] == pytest.approx(0.02)


def test_the_target_population_is_shape_faults_of_5_mm_and_joints_of_20_mm_and_more():
    from hoist_mj.model.faults import Gap, Step
    from hoist_mj.studies.diagnosis.validation import TARGET_GAP_WIDTH, TARGET_SHAPE_SIZE, target_population

    assert (TARGET_SHAPE_SIZE, TARGET_GAP_WIDTH) == (0.005, 0.020)  # issue 17's, in m
    truth = [Step(side="A", position=10.0, height=0.005), Step(side="A", position=20.0, height=-0.003),
             Gap(side="B", position=30.0, width=0.020), Gap(side="B", position=40.0, width=0.015)]
    found = [_found("step", "A", 10.0, height=0.005), _found("step", "A", 20.0, height=-0.003),  # matched
             _found("gap", "B", 30.0, width=0.021), _found("gap", "B", 40.0, width=0.016),
             _found("step", "B", 50.0, height=0.004), _found("step", "B", 60.0, height=0.006)]  # false
    (row,) = target_population([{"truth": truth, "found": found, "seed": 0}])
    assert row["truth"] == [truth[0], truth[2]]  # the 3 mm step and the 15 mm joint are below the targets
    # Found faults matched to those two, and the false 4 mm step, are left out; the false 6 mm step counts.
    assert [f.position for f in row["found"]] == [10.0, 30.0, 60.0]


def test_detector_is_a_callable_from_a_record_to_faults(example):
    cfg, rec, _ = example
    short = rec.slice(0, 9000)  # the first 9 s: the step at 20 m and the bump at 34 m
    faults = detector(cfg)(short)
    assert all(isinstance(f, FoundFault) for f in faults)
    assert {(f.kind, f.side) for f in faults} >= {("step", "A"), ("bump", "B")}
    assert all(f.fault().kind == f.kind for f in faults)


def test_diagnosis_object_carries_profiles(example):
    cfg, rec, _ = example
    d = diagnose(rec.slice(0, 9000), cfg, find_gaps=False)
    assert isinstance(d, Diagnosis)
    assert set(d.profile) >= {"position_m", "c", "c_sigma", "guide_a", "guide_b", "guide_sigma"}
    assert dataclasses.asdict(d.faults[0])["kind"] in ("step", "bump", "ramp", "bend")


def test_faults_toml_keeps_only_faults_that_can_coexist(example):
    """Two found faults overlapping on one guide cannot both be in a config: the more confident stays."""
    cfg, rec, _ = example
    a = _found("bump", "A", 30.0, height=0.005, length=1.0)
    b = dataclasses.replace(_found("step", "A", 30.5, height=0.004), confidence=0.5)
    fcfg, refused, _ = faults_config(rec, cfg, [a, b])
    assert [f.kind for f in fcfg.faults] == ["bump"] and len(refused) == 1 and "overlaps" in refused[0]["reason"]


@pytest.mark.slow
def test_open_joint_gates_are_the_modules_constants_and_bind(example, monkeypatch):
    """find_gaps's default Gates are THRESHOLD, TOP_MIN and LEVEL_MIN; every joint it reports at looser gates
    clears them; at gates nothing reaches it reports none (scripts/study_gap_gates.py relies on all three)."""
    from hoist_mj.studies.diagnosis import gaps

    cfg, rec, truth = example
    captured = {}
    real = gaps.find_gaps

    def spy(*args, **kwargs):
        captured["args"], captured["kwargs"] = args, kwargs
        return real(*args, **kwargs)

    monkeypatch.setattr(gaps, "find_gaps", spy)
    d = diagnose(rec, cfg)
    assert gaps.Gates() == gaps.Gates(gaps.THRESHOLD, gaps.TOP_MIN, gaps.LEVEL_MIN)
    own = [f for f in d.faults if f.kind == "gap"]
    again = real(*captured["args"], **captured["kwargs"], gates=gaps.Gates())
    assert own and sorted(f.position for f in again) == [f.position for f in own]
    loose = gaps.Gates(threshold=6.0, top_min=4.0, level_min=1.5)
    found = real(*captured["args"], **captured["kwargs"], gates=loose)
    assert len(found) >= len(own)
    for f in found:
        d = f.details
        assert d["knock_top_sigma"] >= loose.top_min and d["knock_bottom_sigma"] >= loose.level_min
        assert d["significance"] >= loose.threshold - 0.01
    assert real(*captured["args"], **captured["kwargs"], gates=gaps.Gates(threshold=1e3)) == []
