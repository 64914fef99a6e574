"""A second hostile probe of diagnose, identify, simulate --record and the record reader (issue 17's check).

Each defect found by probing as a new user would, with its outcome: a one-line error naming the input,
a warning, or the right number.  The first probe's cases are in test_diagnose_hostile.py.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hostile_inputs import one_line_error

from hoist_mj.cli import diagnose_cmd
from hoist_mj.cli.main import main
from hoist_mj.model.config_io import config_from_dict, load_config
from hoist_mj.model.record import Record, read_record, record_text, write_record
from hoist_mj.studies.diagnosis.channels import build_channels
from hoist_mj.studies.diagnosis.estimator import _plant_warnings, diagnose, positions_of
from hoist_mj.studies.diagnosis.scale import AGREE_MIN, estimate_scale, level_agreement

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "records"
#: The example trip's own cycle (scripts/make_example_record.py), for records without position_m.
CYCLE = {"profile": "trapezoid", "speed": 9.0, "acceleration": 1.0, "deceleration": 1.0, "travel": 126.0,
         "duration": 24.0}


@pytest.fixture(scope="module")
def rec():
    """The example record's first 9 s (its step A +8 mm at 20 m and bump B +6 mm at 34 m)."""
    return read_record(EXAMPLE / "trip.csv").slice(0, 9001)


@pytest.fixture(scope="module")
def lines(rec):
    return record_text(rec).splitlines()


def _write(tmp_path, lines, name="r.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _refused(capsys, path, tmp_path, *needles):
    assert main(["diagnose", str(path), "--config", str(EXAMPLE / "plant.toml"), "--out", str(tmp_path / "out"),
                 "--no-resimulate"]) == 2
    line = one_line_error(capsys)
    for n in needles:
        assert n in line, line
    assert str(path) in line
    return line


def _map(lines, col, fn):
    """``lines`` with column ``col`` of every sample row replaced by ``fn(value)``."""
    k = lines[0].split(",").index(col)
    out = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        cells[k] = repr(float(fn(float(cells[k]))))
        out.append(",".join(cells))
    return out


# --------------------------------------------------------------------------- the file's shape
@pytest.mark.parametrize("sep,label", [(";", "semicolons"), ("\t", "tabs")])
def test_a_record_separated_by_semicolons_or_tabs_says_so(tmp_path, capsys, lines, sep, label):
    """A European spreadsheet's export: the header was reported as one unknown column 140 characters long."""
    path = _write(tmp_path, [line.replace(",", sep) for line in lines[:50]])
    _refused(capsys, path, tmp_path, f"separated by {label}, not commas", "'.' as the decimal point")


def test_a_comment_line_first_says_the_header_must_come_first(tmp_path, capsys, lines):
    path = _write(tmp_path, ["# logged by the shaft survey rig"] + lines[:50])
    _refused(capsys, path, tmp_path, "the first line is a comment", "allowed the header")


def test_an_upper_case_header_suggests_the_column(tmp_path, capsys, lines):
    """'TIME_S' got no suggestion (the match was case-sensitive); a quoted name keeps its suggestion."""
    path = _write(tmp_path, [lines[0].replace("time_s", "TIME_S")] + lines[1:50])
    _refused(capsys, path, tmp_path, "unknown column 'TIME_S'", "did you mean 'time_s'?")
    path = _write(tmp_path, [lines[0].replace("acc_top_m_s2", '"Acc_Top_m_s2"')] + lines[1:50])
    _refused(capsys, path, tmp_path, "did you mean 'acc_top_m_s2'?")


def test_time_in_milliseconds_is_named(tmp_path, capsys, lines):
    path = _write(tmp_path, _map(lines, "time_s", lambda t: 1000.0 * t))
    _refused(capsys, path, tmp_path, "sampled at 1 Hz", "is time_s in seconds (not milliseconds)?")


def test_a_position_in_millimetres_is_refused(tmp_path, capsys, lines):
    """It was accepted: the diagnosis ran on a container rising at 9 km/s."""
    path = _write(tmp_path, _map(lines, "position_m", lambda z: 1000.0 * z))
    _refused(capsys, path, tmp_path, "position_m rises at", "m/s", "up to 50 m/s", "not mm or cm")


def test_an_encoders_counts_in_steps_pass_the_speed_check(tmp_path, lines):
    """The speed is read over 0.1 s: a 2 cm encoder quantum (20 m/s over one 1 ms sample) is no error."""
    path = _write(tmp_path, _map(lines, "position_m", lambda z: 0.02 * np.floor(z / 0.02)))
    assert read_record(path).n == len(lines) - 1


def test_clock_time_without_a_position_column_names_the_cause(tmp_path, capsys, lines):
    """A logger's epoch seconds and no position_m: the heights come from the config's cycle, which had ended
    long before; it was refused as "the container travels 0 m"."""
    k = lines[0].split(",").index("position_m")
    cut = [",".join(c for i, c in enumerate(line.split(",")) if i != k) for line in lines]
    path = _write(tmp_path, _map(cut, "time_s", lambda t: 1.7e9 + t))
    _refused(capsys, path, tmp_path, "time_s starts at 1.7e+09 s, after the config's hoisting cycle ends",
             "give position_m or shift time_s")
    # With position_m the clock's origin does not matter.
    assert read_record(_write(tmp_path, _map(lines, "time_s", lambda t: 1.7e9 + t), "p.csv")).n == len(lines) - 1


def test_absurd_accelerations_are_refused_without_an_overflow(tmp_path, capsys, lines):
    """1e300 m/s^2 overflowed the RMS (a RuntimeWarning) and was read with a mere warning."""
    path = _write(tmp_path, _map(lines, "acc_top_m_s2", lambda a: 1e300 * a))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        line = _refused(capsys, path, tmp_path, "column 'acc_top_m_s2'", "m/s^2", "below 1e+06")
    assert "row " in line


def test_accelerations_in_mm_per_s2_still_only_warn(tmp_path, lines):
    """The issue asks a warning for the wrong unit: mm/s^2 (x 1000) stays below the refusal."""
    rec = read_record(_write(tmp_path, _map(lines, "acc_top_m_s2", lambda a: 1000.0 * a)))
    assert any("is the column in m/s^2" in w for w in rec.warnings)


def test_a_dead_stroke_sensor_warns(tmp_path, lines):
    """A stroke column of zeros (a sensor not logged, exported as 0) was used silently: every side wrong."""
    path = _write(tmp_path, _map(lines, "stroke_3_m", lambda s: 0.0))
    rec = read_record(path)
    assert len(rec.warnings) == 1
    assert "stroke_3_m is constant" in rec.warnings[0] and "--accelerations-only" in rec.warnings[0]


# --------------------------------------------------------------------------- the plant and the heights
def _agreement(rec, cfg):
    ch = build_channels(rec, cfg.hoist, cfg.scenario.damper, positions_of(rec, cfg))
    return ch, level_agreement(ch)


@pytest.mark.parametrize("scenario,expect_warning", [
    (CYCLE, False),
    ({**CYCLE, "speed": 6.0}, True),  # the cruise speed mistyped
    ({}, True),  # no cycle at all: the default constant 9 m/s read for a trapezoid from rest
])
def test_a_config_whose_motion_is_not_the_records_warns(rec, scenario, expect_warning):
    """A record without position_m is mapped to heights by the config's cycle; a wrong cycle gave a silent
    answer (0 faults at 6 m/s, 1 at constant speed: the two shoe levels no longer see one guide).  Measured
    correlations: 0.99 right, 0.61 at 6 m/s, -0.14 at constant speed (the threshold is 0.75)."""
    cfg = config_from_dict({"faults": [], "scenario": scenario})
    ch, agree = _agreement(rec.without("position"), cfg)
    assert agree["judged"]
    assert (agree["correlation"] < AGREE_MIN) == expect_warning
    found = _plant_warnings(rec.without("position"), ch, estimate_scale(ch))
    assert any("do not see the same guide" in w and "hoisting cycle" in w for w in found) == expect_warning


def test_a_record_of_sensor_noise_alone_is_not_judged(rec):
    """Nothing to compare on a featureless guide: no warning (noise alone correlates near 0)."""
    rng = np.random.default_rng(3)
    noise = Record(time=rec.time, acc_top=0.022 * rng.standard_normal(rec.n),
                   acc_bottom=0.022 * rng.standard_normal(rec.n), position=rec.position,
                   strokes=1e-5 * rng.standard_normal((rec.n, 4)))
    _, agree = _agreement(noise, load_config(EXAMPLE / "plant.toml"))
    assert not agree["judged"]


@pytest.mark.slow
def test_strokes_without_currents_and_no_dampers_option_warn(tmp_path, capsys, rec):
    """The example trip had the fuzzy skyhook; without its currents the default (no damper) read the tyre
    stiffness 23 % off and the bump at 3.3 mm instead of 6: silently.  Now two warnings: the assumption
    taken, and the scale read far from 1."""
    path = tmp_path / "nocurrents.csv"
    write_record(path, rec.without("currents"))
    assert main(["diagnose", str(path), "--config", str(EXAMPLE / "plant.toml"), "--out", str(tmp_path / "out"),
                 "--no-resimulate"]) == 0
    err = capsys.readouterr().err
    assert "no current columns and no --dampers" in err and "--dampers passive_off / passive_on" in err
    assert "the plant's scale read from the record is 1.2" in err
    # Saying it explicitly silences the first warning.
    args = type("A", (), {"dampers": "none"})()
    assert diagnose_cmd._dampers(args, rec.without("currents")) == ("none", [])


def test_a_record_at_200_hz_is_diagnosed(tmp_path, rec):
    """The lowest rate the format allows: the example's first 9 s averaged over 5 ms (an anti-aliased logger).
    Both faults found on their guides, the step within 1 cm and 5 % (measured 7.74 mm at 19.996 m); a warning
    that open joints go unreported below 1 kHz."""
    k, n = 5, (rec.n // 5) * 5

    def mean(v):
        return v[:n].reshape(-1, k, *v.shape[1:]).mean(axis=1)

    r200 = Record(time=rec.time[:n:k], acc_top=mean(rec.acc_top), acc_bottom=mean(rec.acc_bottom),
                  position=rec.position[:n:k], strokes=rec.strokes[:n:k], currents=rec.currents[:n:k])
    path = tmp_path / "r200.csv"
    write_record(path, r200)
    cfg = load_config(EXAMPLE / "plant.toml")
    back = read_record(path, cfg.hoist, cfg.scenario)
    assert back.rate_hz == pytest.approx(200.0)
    d = diagnose(back, cfg)
    # Open joints are searched for in 1 kHz records only: said (the example's 30 mm joint is missed at 200 Hz).
    assert any("sampled at 200 Hz: open joints" in w for w in d.warnings)
    kinds = sorted((f.kind, f.side) for f in d.faults)
    assert kinds == [("bump", "B"), ("step", "A")]
    step = next(f for f in d.faults if f.kind == "step")
    assert abs(step.position - 20.0) < 0.01
    assert step.main_size == pytest.approx(0.008, rel=0.05)


# --------------------------------------------------------------------------- identify and simulate --record
def test_identify_warns_of_parameters_the_record_does_not_determine():
    """Fitting every parameter on the example's first 9 s gave m_r +119 % +- 160 kg and c_r +133 % with no
    word; the values are reported, with a warning per undetermined one."""
    params = {"m": {"value": 12794.0, "sigma": 54.0, "unit": "kg", "at_bound": False},
              "m_r": {"value": 109.0, "sigma": 160.0, "unit": "kg", "at_bound": False},
              "c_r": {"value": 149.1, "sigma": 10.0, "unit": "N*s/m", "at_bound": True}}
    found = diagnose_cmd._undetermined(params)
    assert len(found) == 2
    assert found[0].startswith("m_r = 109 kg is not determined") and "147 %" in found[0]
    assert "stopped at the search bound" in found[1]


def test_simulate_says_where_the_record_went(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text("[scenario]\nduration = 2.5\n")
    rec = tmp_path / "deeper" / "trip.csv"
    assert main(["simulate", "--config", str(cfg), "--controller", "none", "--plant", "analytic",
                 "--out", str(tmp_path / "o"), "--record", str(rec)]) == 0
    assert f"the record {rec}" in capsys.readouterr().out
    assert read_record(rec).n == 2501


def test_identify_names_the_faults_option_when_its_file_is_bad(tmp_path, capsys, rec):
    path = tmp_path / "r.csv"
    write_record(path, rec)
    for faults, needle in ((tmp_path / "missing.toml", "no such file"), (path, "not valid TOML")):
        assert main(["identify", str(path), "--faults", str(faults), "--out", str(tmp_path / "o")]) == 2
        line = one_line_error(capsys)
        assert line.startswith("hoist-mj identify: error: --faults: ") and needle in line and str(faults) in line


@pytest.mark.slow
def test_a_record_edited_between_two_runs_is_read_afresh(tmp_path, capsys, rec):
    """Nothing is cached between runs: the same file name and --out folder, the record cut to its first 7.3 s
    (both shoe levels past the step at 20 m, neither past the bump at 34 m), and the second run says so."""
    import json

    path = tmp_path / "trip.csv"
    out = tmp_path / "out"
    args = ["diagnose", str(path), "--config", str(EXAMPLE / "plant.toml"), "--out", str(out), "--no-resimulate",
            "--json"]
    write_record(path, rec)
    assert main(args) == 0
    first = json.loads((out / "diagnosis.json").read_text())
    write_record(path, rec.slice(0, 7301))
    assert main(args) == 0
    second = json.loads((out / "diagnosis.json").read_text())
    assert (first["samples"], second["samples"]) == (9001, 7301)
    assert {f["kind"] for f in first["faults"]} == {"step", "bump"}
    assert [f["kind"] for f in second["faults"]] == ["step"]
    assert [f.kind for f in load_config(out / "faults.toml").faults] == ["step"]
