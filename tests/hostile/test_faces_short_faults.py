"""Short and sharp guide faults on the prototype (issue 21): each resolved to its number, or warned about.

The prototype's window used to hold the face as 25 mm chords and activate the chord under the roller
centre: a 5 mm x 20 mm bump gave 0.4 % of its analytic first-impact peak (0.0004 against 0.115 m/s^2),
a 40 mm x 1 mm bump 1.7 %, with exit 0 and no warning.  These tests hold the fix: the envelope is right
for every fault (against brute force), the prototype's own rim follows a brute-force envelope, the two
plants agree where the control tick resolves the fault, and a run says so where it does not.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.model.faults import Bend, Bump, GuideProfile, Ramp
from hoist_mj.sim import loop
from hoist_mj.sim.events import run_warnings
from hoist_mj.sim.prototype import Prototype
from hoist_mj.studies.metrics import impact_peak

R = 0.15
ROOT = Path(__file__).resolve().parents[2]


def _peaks(faults, duration=1.0):
    cfg = config_from_dict({"faults": faults, "scenario": {"duration": duration}})
    out = {}
    for plant in ("prototype", "analytic"):
        res = loop.run(cfg, "none", plant_kind=plant)
        out[plant] = (impact_peak(res["t"], res["acc"], cfg), res.meta)
    return out["prototype"], out["analytic"]


@pytest.mark.parametrize("fault, before", [
    ({"kind": "bump", "height": 0.005, "length": 0.02}, 0.004),
    ({"kind": "bump", "height": 0.04, "length": 0.001}, 0.017),
    ({"kind": "bump", "height": 0.005, "length": 0.06}, 0.78),
    ({"kind": "bump", "height": 0.005, "length": 0.08}, 1.22),
    ({"kind": "bump", "height": 0.005, "length": 0.1}, 1.19),
    ({"kind": "bend", "amplitude": 0.005, "length": 0.02}, 0.004),
    ({"kind": "bend", "amplitude": 0.005, "length": 0.03}, 0.003),
])
def test_short_faults_give_the_analytic_first_impact_on_the_prototype(fault, before):
    """Prototype / analytic first-impact peak within 5 % (measured 0.974-1.002; ``before`` is the ratio of
    the chord window), no warning: at 9 m/s these faults' roller paths last 6-24 control ticks."""
    (p, meta), (a, _) = _peaks([{"position": 8.5, **fault}])
    assert p == pytest.approx(a, rel=0.05), (p, a, before)
    assert not meta["events"]["face_unresolved"]


@pytest.mark.parametrize("fault", [
    Bump(height=0.04, length=0.001), Bump(height=0.005, length=0.02), Bump(height=-0.02, length=0.004),
    Bump(height=0.0005, length=1e-6), Bend(amplitude=0.005, length=0.01), Bend(amplitude=-0.03, length=0.05),
    Ramp(height=0.03, length=0.0002), Ramp(height=-0.02, length=0.01),
])
def test_envelope_of_short_faults_against_brute_force(fault):
    """The sampled envelope (both plants read it) against the highest circle over the face sampled every
    0.5 um near the fault (its own error < 1e-9 m) and its crest: within 0.1 % of the fault's height.  The
    old R/200 grid put a 40 mm x 1 mm bump's envelope at half its height."""
    prof = GuideProfile("A", ((0, fault),), R)
    a, b = fault.span()
    z = np.linspace(a - R, b + R, 301)
    zp = np.unique(np.concatenate([np.linspace(a - R, a, 20001), np.linspace(a, b, 4001),
                                   np.linspace(b, b + R, 20001), [0.5 * (a + b)]]))
    yp = fault.offset(zp)
    ref = np.array([np.max(yp - R + np.sqrt(np.clip(R * R - (zi - zp) ** 2, 0.0, None))
                           - np.where(np.abs(zi - zp) < R, 0.0, np.inf)) for zi in z])
    height = abs(getattr(fault, "height", getattr(fault, "amplitude", 0.0)))
    np.testing.assert_allclose(prof.envelope(z)[0], ref, atol=1e-3 * height)


def _brute_envelope(faults, z):
    """Highest circle over the summed face, sampled every 5 um, its edges (both limits) and bump crests:
    from the faults' own offsets only, none of the envelope code."""
    def offset(zz, left=False):
        return sum(f.offset(zz, left) for f in faults)
    breaks = np.array([b for f in faults for b in f.breaks()])
    crests = np.array([f.position + 0.5 * f.length for f in faults if f.kind == "bump"])
    out = np.empty(len(z))
    for i, zi in enumerate(z):
        zs = np.concatenate([np.arange(zi - R, zi + R, 5e-6), crests, breaks])
        zp = np.concatenate([zs, breaks])
        yp = np.concatenate([offset(zs), offset(breaks, left=True)])
        ok = np.isfinite(yp) & (np.abs(zp - zi) < R)
        out[i] = np.max(yp[ok] - R + np.sqrt(R * R - (zi - zp[ok]) ** 2))
    return out


@pytest.mark.slow
def test_prototype_rim_follows_a_brute_force_envelope_over_bump_random_step_and_gap():
    """The prototype's face is built from the envelope code, so it is checked here against an independent
    computation: the recorded centre of roller 3's rim (lab x, plus its contact penetration beyond the
    preload's) at every tick over a 5 mm x 20 mm bump, 2 mm RMS random irregularity down to 5 cm waves
    with a 3 mm step inside it, and a 50 mm gap, against a brute-force sphere over the summed face.
    Tolerance 50 um (1 % of the bump; measured 33 um at most, 9 um at the 99th percentile); a tick the
    rim is off its face (a rim bounce, at most 3 here) has no penetration to add and is left out."""
    cfg = config_from_dict({"scenario": {"duration": 1.0}, "faults": [
        {"kind": "bump", "height": 0.005, "length": 0.02, "position": 8.5},
        {"kind": "random", "rms": 0.002, "wavelength_min": 0.05, "wavelength_max": 0.5, "start": 9.5,
         "end": 11.0, "seed": 4},
        {"kind": "step", "height": 0.003, "position": 10.2},
        {"kind": "gap", "width": 0.05, "position": 11.5}]})
    plant = Prototype(cfg)
    m, d = plant.model, plant.data
    body, geom = m.body("roller_3").id, m.geom("roller_3").id

    def penetration():
        mujoco.mj_forward(m, d)  # contacts of the present state with the boxes of the tick to come
        dist = [c.dist for c in d.contact[:d.ncon] if geom in (c.geom1, c.geom2)]
        return -min(dist) if dist else np.nan

    plant.reset()
    x0, pen0 = float(d.xpos[body, 0]), penetration()
    rows = []
    for _ in range(cfg.scenario.n_ticks):
        plant.set_damper_forces(np.zeros(4))
        plant.advance()
        pen = penetration()
        z = float(d.xpos[body, 2])
        if 8.3 < z < 11.8:
            rows.append((z, float(d.xpos[body, 0]) - x0 + pen - pen0))
    rows = np.array(rows)
    flying = np.isnan(rows[:, 1])  # a tick the rim is off its face (a rim bounce: no penetration to add)
    assert flying.sum() <= 3
    rows = rows[~flying]
    env = _brute_envelope(cfg.faults, rows[:, 0])
    assert np.ptp(env) > 0.005  # the faults are there
    np.testing.assert_allclose(rows[:, 1], env, atol=50e-6)


@pytest.mark.parametrize("fault", [
    {"kind": "bump", "height": 0.0005, "length": 0.02, "position": 8.5},
    {"kind": "random", "rms": 0.001, "wavelength_min": 0.02, "wavelength_max": 0.1, "start": 8.5, "end": 9.5},
    {"kind": "step", "height": -0.0003, "position": 8.5},
])
def test_a_fault_the_tick_cannot_resolve_is_warned_about(fault):
    """A 0.5 mm x 20 mm bump (its crest lasts 1.9 ticks at 9 m/s; 11 % low against a 0.25 ms tick), waves of
    2 cm, a 0.3 mm step away from the rollers (its arc: 1 tick): one warning line naming the fault and the
    control period that resolves it."""
    (_, meta), _ = _peaks([fault])
    lines = [w for w in run_warnings(meta) if w.startswith("guide face unresolved")]
    assert len(lines) == 1 and f"faults[0] ({fault['kind']})" in lines[0] and "control_period <=" in lines[0]


def _cli(tmp_path, toml, *args):
    import subprocess
    import sys
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml)
    return subprocess.run([sys.executable, "-m", "hoist_mj.cli", "simulate", "--config", str(cfg), "--controller",
                           "none", "--out", str(tmp_path / "out"), *args], capture_output=True, text=True, cwd=ROOT)


SMALL_BUMP = """[scenario]
duration = 2.0
[[faults]]
kind = "bump"
height = 0.0005
length = 0.02
position = 8.5
"""


@pytest.mark.slow
def test_cli_prints_the_warning_and_strict_exits_3(tmp_path):
    loose = _cli(tmp_path, SMALL_BUMP)
    assert loose.returncode == 0
    warned = [ln for ln in loose.stderr.splitlines() if "warning: guide face unresolved" in ln]
    assert len(warned) == 1 and "faults[0] (bump)" in warned[0]
    assert _cli(tmp_path, SMALL_BUMP, "--strict").returncode == 3
    resolved = _cli(tmp_path, SMALL_BUMP.replace("0.0005", "0.005"), "--strict")
    assert resolved.returncode == 0 and "unresolved" not in resolved.stderr


@pytest.mark.slow
def test_random_waves_too_short_to_sample_are_refused_in_one_line(tmp_path):
    """0.5 mm waves over 490 m would need more face samples than a guide holds: refused before any run,
    naming the fault, its field, value, unit and the limit (not 4 minutes of spline building)."""
    # Two bounds apply: the face samples a guide holds (a few mm here) and the spline's build time
    # (random_profile.MAX_SPLINE_POINTS: >= 0.098 m over 490 m); the stricter one speaks.
    with pytest.raises(ParameterError, match=r"faults\[0\]: RandomIrregularity.wavelength_min = "
                                             r"0.0005 m is invalid: allowed >= 0.098 m for this 490 m stretch"):
        config_from_dict({"faults": [{"kind": "random", "rms": 0.001, "wavelength_min": 0.0005,
                                      "start": 10.0, "end": 500.0}]})
    res = _cli(tmp_path, '[[faults]]\nkind = "random"\nwavelength_min = 0.0005\nstart = 10.0\nend = 500.0\n')
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "wavelength_min = 0.0005 m is invalid" in res.stderr


def test_a_fault_longer_than_a_guide_can_sample_is_refused_naming_its_length():
    with pytest.raises(ParameterError, match=r"faults\[0\] \(bump\): Bump.length = 10000.0 m is invalid: "
                                             r"allowed a fault at most 4\d\d\d.\d m long"):
        config_from_dict({"faults": [{"kind": "bump", "height": 0.01, "length": 1e4}]})
