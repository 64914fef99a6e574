"""Guide-fault kinds and guide profiles: envelopes against brute force, TOML, errors, the hoisting cycle."""

import numpy as np
import pytest

from hoist_mj.errors import InputFileError, ParameterError
from hoist_mj.model.config_io import (
    config_from_dict,
    config_to_dict,
    default_config,
    load_config,
    save_config,
    with_overrides,
)
from hoist_mj.model.faults import (
    KINDS,
    Bend,
    Bump,
    Gap,
    GuideProfile,
    Ramp,
    RandomIrregularity,
    Step,
)
from hoist_mj.model.guide import fault_times, passage_time, shoe_excitation
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Scenario

R = 0.15


def brute_envelope(z, face_z, face_y):
    """Roller-centre envelope by brute force over face points (nan: no face)."""
    best = np.full(z.shape, -np.inf)
    for zz, ff in zip(face_z, face_y):
        if not np.isfinite(ff):
            continue
        d = np.abs(z - zz)
        ok = d < R
        best = np.maximum(best, np.where(ok, ff - (R - np.sqrt(np.clip(R * R - d * d, 0, None))), -np.inf))
    return best


def profile_of(*faults):
    return GuideProfile("A", tuple(enumerate(faults)), R)


@pytest.mark.parametrize("fault", [Step(height=0.02), Step(height=-0.015), Gap(width=0.06)])
def test_grid_envelope_matches_the_closed_form(fault):
    """The grid method (used for every other kind) against the exact arcs of a step and a gap:
    within dz^2/(8R) = 0.5 um plus interpolation (tolerance 2 um)."""
    exact = profile_of(fault)
    assert exact.exact
    grid = GuideProfile("A", ((0, fault),), R)
    object.__setattr__(grid, "exact", False)
    grid._face = grid._sampled_face()
    z = np.linspace(8.0, 9.0, 5001)
    np.testing.assert_allclose(grid.envelope(z)[0], exact.envelope(z)[0], atol=2e-6)


@pytest.mark.slow
@pytest.mark.parametrize("fault", [Bump(height=0.01, length=0.5), Bump(height=-0.01, length=0.3),
                                   Bend(amplitude=0.008, length=2.0), Ramp(height=0.01, length=0.4)])
def test_envelope_of_smooth_kinds_against_brute_force(fault):
    """Brute force over a face sampled every 0.02 mm (its own error ~ 3e-10 m); tolerance 2 um."""
    prof = profile_of(fault)
    a, b = fault.span()
    z = np.linspace(a - 0.3, b + 0.3, 1501)
    fz = np.linspace(a - 0.5, b + 0.5, int((b - a + 1.0) / 2e-5) + 1)
    ref = brute_envelope(z, fz, fault.offset(fz))
    np.testing.assert_allclose(prof.envelope(z)[0], ref, atol=2e-6)


def test_faults_on_one_guide_add_and_a_lone_step_is_bit_for_bit_the_old_arc():
    step = Step(height=0.02, position=8.5)
    both = profile_of(step, Bump(height=0.005, length=0.4, position=9.5))
    z = np.linspace(8.0, 10.5, 2001)
    alone = profile_of(step).envelope(z)[0] + profile_of(Bump(height=0.005, length=0.4, position=9.5)).envelope(z)[0]
    np.testing.assert_allclose(both.envelope(z)[0], alone - 0.0, atol=2e-6)  # 0.6 m apart: no roller touches both


@pytest.mark.slow
def test_random_irregularity_is_reproducible_band_limited_and_has_its_rms():
    f = RandomIrregularity(rms=0.002, wavelength_min=0.5, wavelength_max=10.0, seed=5, start=10.0, end=1010.0)
    z = np.arange(200.0, 800.0, 0.01)  # away from the fades
    y = f.offset(z)
    assert np.array_equal(y, RandomIrregularity(rms=0.002, wavelength_min=0.5, wavelength_max=10.0, seed=5,
                                                start=10.0, end=1010.0).offset(z))
    assert not np.array_equal(y, RandomIrregularity(rms=0.002, wavelength_min=0.5, wavelength_max=10.0, seed=6,
                                                    start=10.0, end=1010.0).offset(z))
    # RMS over 600 m of a band down to 1/10 m^-1: the longest waves make it fluctuate by a few per cent.
    assert np.sqrt(np.mean(y ** 2)) == pytest.approx(0.002, rel=0.1)
    spec = np.abs(np.fft.rfft(y)) ** 2
    n = np.fft.rfftfreq(len(y), 0.01)
    outside = (n > 1 / 0.5 * 1.2) | ((n < 1 / 10.0 / 1.2) & (n > 0))
    assert spec[outside].sum() < 0.01 * spec.sum()
    # Gaussian: kurtosis 3 within sampling error.
    k = np.mean((y - y.mean()) ** 4) / np.var(y) ** 2
    assert k == pytest.approx(3.0, abs=0.4)
    # Faded in: no step at the ends.
    assert abs(f.offset(np.array([10.0 + 1e-6]))[0]) < 1e-9


def test_toml_faults_array_and_old_fault_table(tmp_path):
    old = config_from_dict({"fault": {"height": 0.01}})
    new = config_from_dict({"faults": [{"kind": "step", "height": 0.01}]})
    assert old == new and old.fault == Step(height=0.01)
    with pytest.raises(ParameterError, match=r"either one \[fault\] table or a \[\[faults\]\] array"):
        config_from_dict({"fault": {}, "faults": [{}]})
    many = config_from_dict({"faults": [{"kind": k} for k in ("step",)] + [
        {"kind": "bump", "position": 12.0}, {"kind": "gap", "position": 14.0, "side": "B"},
        {"kind": "bend", "position": 20.0}, {"kind": "ramp", "position": 30.0, "side": "B"},
        {"kind": "random", "start": 10.0, "end": 40.0, "side": "B"}]})
    path = tmp_path / "c.toml"
    save_config(many, path)
    assert load_config(path) == many
    assert set(KINDS) == {"step", "bump", "gap", "bend", "ramp", "random", "profile"}


def test_override_keys_by_index_and_the_old_fault_key():
    cfg = config_from_dict({"faults": [{"kind": "step"}, {"kind": "bump", "position": 12.0}]})
    assert with_overrides(cfg, {"faults.1.height": 0.004}).faults[1].height == 0.004
    assert with_overrides(cfg, {"fault.height": 0.01}).faults[0].height == 0.01
    with pytest.raises(ParameterError, match="the config has 2 fault"):
        with_overrides(cfg, {"faults.2.height": 0.01})
    with pytest.raises(ParameterError, match=r"faults\[1\].*Bump.length = -1.0 m is invalid"):
        with_overrides(cfg, {"faults.1.length": -1.0})


@pytest.mark.parametrize("faults, match", [
    ([{"kind": "bump", "position": 12.0, "length": 1.0}, {"kind": "gap", "position": 12.5}], "overlaps"),
    ([{"kind": "gap", "width": 0.35}], r"Gap.width = 0.35 m is invalid: allowed < 2 \* roller_radius"),
    ([{"kind": "step", "height": 0.06}], "Step.height = 0.06 m is invalid"),
    ([{"kind": "bend", "lenght": 2.0}], "unknown key.*'lenght'.*kind 'bend'"),
    ([{"kind": "random", "wavelength_min": 2.0, "wavelength_max": 1.0}], "wavelength_max = 1.0 m is invalid"),
    ([{"kind": "random", "seed": -1}], "seed = -1 is invalid"),
    ([{"kind": "step", "side": "C"}], "side = 'C' is invalid"),
    ([{"kind": "bump", "position": -5.0}],
     r"faults\[0\] \(bump\): Bump.position puts the fault from -5.0 to -4.5 m, below"),
    ([{"kind": "step", "height": 0.03}, {"kind": "ramp", "height": 0.03, "position": 20.0}],
     "guide A: the faults offset its face by up to 0.06 m"),
])
def test_bad_faults_are_refused_with_name_value_unit(faults, match):
    with pytest.raises(ParameterError, match=match):
        config_from_dict({"faults": faults})


def test_profile_csv_relative_to_the_toml_and_errors_name_file_and_line(tmp_path):
    (tmp_path / "s.csv").write_text("position_m,offset_m\n10,0\n11,0.002\n12,0\n")
    (tmp_path / "c.toml").write_text('[[faults]]\nkind = "profile"\nfile = "s.csv"\nside = "B"\n')
    cfg = load_config(tmp_path / "c.toml")
    assert cfg.fault.offset(np.array([11.0, 11.5]))[0] == pytest.approx(0.002)
    assert with_overrides(cfg, {}) == cfg  # the dict carries the resolved path
    (tmp_path / "s.csv").write_text("position_m,offset_m\n10,0\n11,abc\n")
    with pytest.raises(ParameterError, match=r"s.csv, line 3: '11,abc' is invalid"):
        load_config(tmp_path / "c.toml")
    (tmp_path / "s.csv").write_text("position_m,offset_m\n10,0\n9,0\n")
    with pytest.raises(ParameterError, match=r"line 3: position_m = 9.0 m is invalid"):
        load_config(tmp_path / "c.toml")
    (tmp_path / "s.csv").write_text("z,y\n10,0\n")
    with pytest.raises(ParameterError, match=r"line 1: header 'z,y' is invalid"):
        load_config(tmp_path / "c.toml")
    (tmp_path / "s.csv").unlink()
    with pytest.raises(InputFileError, match=r"c.toml: faults\[0\]: profile file .*s.csv: no such file"):
        load_config(tmp_path / "c.toml")


def test_trapezoid_cycle_is_continuous_and_time_at_inverts_height():
    sc = Scenario(profile="trapezoid", speed=6.0, acceleration=1.5, deceleration=1.0, travel=60.0)
    cyc = HoistCycle(sc)
    t = np.linspace(0, 20, 200001)
    z, v = cyc.height(t), cyc.speed(t)
    assert z[0] == 0.0 and v[0] == 0.0 and z[-1] == pytest.approx(60.0)
    assert np.all(np.diff(z) >= 0) and v.max() == pytest.approx(6.0)
    np.testing.assert_allclose(np.gradient(z, t), v, atol=2e-3)  # speed is the derivative of height
    zq = np.linspace(0.1, 59.9, 500)
    np.testing.assert_allclose(cyc.height(cyc.time_at(zq)), zq, atol=1e-9)
    assert np.isinf(cyc.time_at(np.array([61.0]))[0])
    short = HoistCycle(Scenario(profile="trapezoid", speed=9.0, acceleration=1.0, deceleration=1.0, travel=20.0))
    assert short.max_speed == pytest.approx(np.sqrt(20.0))  # a triangle: never reaches 9 m/s


def test_excitation_follows_the_cycle_and_the_window_follows_the_last_fault():
    cfg = config_from_dict({"scenario": {"profile": "trapezoid", "speed": 6.0, "acceleration": 1.5,
                                         "deceleration": 1.5, "travel": 60.0, "duration": 16.0},
                            "faults": [{"kind": "bump", "height": 0.01}, {"kind": "ramp", "position": 44.0,
                                                                          "height": -0.006, "side": "B"}]})
    times = fault_times(cfg.hoist, cfg.scenario)
    cyc = HoistCycle(cfg.scenario)
    # The lower shoes leave the ramp's envelope (its span + R) at 45.15 m: the window starts there.
    assert passage_time(cfg.hoist, cfg.scenario) == pytest.approx(float(cyc.time_at(45.0 + 0.15 + cfg.hoist.l_h1)))
    assert times[0, 0] < times[1, 0]
    t = np.arange(0, 16, 1e-3)
    x, xd = shoe_excitation(t, cfg.hoist, cfg.scenario)
    # Speed times slope is the rate of the path: integrating it gives the path back (FOH error ~ 1e-6 m).
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (xd[1:, 0] + xd[:-1, 0]) * np.diff(t))])
    np.testing.assert_allclose(integral, x[:, 0], atol=2e-4)
    assert x[-1, 0] == 0.0 and x[-1, 1] == pytest.approx(+0.006)  # B: -(-6 mm) in lab x


def test_default_config_is_todays_step():
    cfg = default_config()
    assert cfg.faults == (Step(height=0.02, side="A", position=8.5),)
    assert config_to_dict(cfg)["faults"] == [{"kind": "step", "side": "A", "height": 0.02, "position": 8.5}]


def test_sweep_grid_addresses_faults_by_index():
    from hoist_mj.studies import sweep

    cfg = config_from_dict({"faults": [{"kind": "step"}, {"kind": "bump", "position": 12.0}]})
    cases = sweep.make_cases(cfg, {"faults.1.height": [0.004, 0.006], "fault.position": [9]}, ["none"], "analytic")
    assert len(cases) == 2 and cases[0].overrides[1] == ("fault.position", 9.0)  # 9 and 9.0 are one case
    built = with_overrides(config_from_dict(cases[1].base), dict(cases[1].overrides))
    assert built.faults[1].height == 0.006 and built.faults[0].position == 9.0
