"""Bad records and hostile conditions for diagnose and identify: one clear line (exit 2), a warning, or the run.

Every class of the issue (missing or misspelled columns, time not increasing, NaN or empty cells, a rate
below 200 Hz, accelerations in the wrong unit, a record shorter than the shoe spacing, a position that
disagrees with the config's motion) and of COMMON.md (a byte-order mark, relative paths from another
folder, a huge file, Ctrl-C, a full disk for the outputs).
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hostile_inputs import one_line_error

from hoist_mj.cli.main import main
from hoist_mj.model import record as record_module
from hoist_mj.model.record import read_record, record_text

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "records"


@pytest.fixture(scope="module")
def trip():
    """The example record's first 9 s (its step at 20 m and bump at 34 m), as text lines."""
    rec = read_record(EXAMPLE / "trip.csv").slice(0, 9001)
    return record_text(rec).splitlines()


def _write(tmp_path, lines, name="r.csv", text=None, data=None):
    path = tmp_path / name
    if data is not None:
        path.write_bytes(data)
    else:
        path.write_text(text if text is not None else "\n".join(lines) + "\n", encoding="utf-8")
    return path


def _diagnose(path, tmp_path, *extra):
    return main(["diagnose", str(path), "--config", str(EXAMPLE / "plant.toml"), "--out", str(tmp_path / "out"),
                 "--no-resimulate", *extra])


def _refused(capsys, path, tmp_path, *needles, extra=()):
    assert _diagnose(path, tmp_path, *extra) == 2
    line = one_line_error(capsys)
    for n in needles:
        assert n in line, line
    assert not (tmp_path / "out" / "faults.toml").exists()
    return line


def _column(lines, name):
    return lines[0].split(",").index(name)


def _edit(lines, row, col, value):
    """``lines`` with cell ``col`` of ``lines[row]`` replaced: the file's row ``row + 1`` (the header is row 1)."""
    out = list(lines)
    cells = out[row].split(",")
    cells[col] = value
    out[row] = ",".join(cells)
    return out


# --------------------------------------------------------------------------- files
def test_missing_file_and_folder(tmp_path, capsys):
    _refused(capsys, tmp_path / "nope.csv", tmp_path, "nope.csv", "no such file")
    _refused(capsys, tmp_path, tmp_path, "is a folder")


def test_empty_file_header_only_and_binary(tmp_path, capsys, trip):
    _refused(capsys, _write(tmp_path, [], text=""), tmp_path, "the file is empty")
    _refused(capsys, _write(tmp_path, [trip[0]]), tmp_path, "no rows under it")
    _refused(capsys, _write(tmp_path, [], data=b"\x89PNG\r\n\x1a\n\x00\xff\xfe"), tmp_path, "not UTF-8")


# --------------------------------------------------------------------------- columns
def test_missing_required_column(tmp_path, capsys, trip):
    k = _column(trip, "acc_top_m_s2")
    lines = [",".join(c for i, c in enumerate(line.split(",")) if i != k) for line in trip]
    _refused(capsys, _write(tmp_path, lines), tmp_path, "required column 'acc_top_m_s2' is missing")


def test_misspelled_column_names_the_right_one(tmp_path, capsys, trip):
    lines = [trip[0].replace("acc_top_m_s2", "acc_top_ms2")] + trip[1:]
    _refused(capsys, _write(tmp_path, lines), tmp_path, "unknown column 'acc_top_ms2'",
             "did you mean 'acc_top_m_s2'")


def test_duplicate_column_and_three_strokes(tmp_path, capsys, trip):
    lines = [trip[0].replace("stroke_2_m", "stroke_1_m")] + trip[1:]
    _refused(capsys, _write(tmp_path, lines), tmp_path, "'stroke_1_m' appears twice")
    k = _column(trip, "stroke_4_m")
    lines = [",".join(c for i, c in enumerate(line.split(",")) if i != k) for line in trip]
    _refused(capsys, _write(tmp_path, lines), tmp_path, "'stroke_4_m' is missing", "all four shoes or none")


# --------------------------------------------------------------------------- cells
def test_time_not_increasing(tmp_path, capsys, trip):
    lines = _edit(trip, 500, 0, trip[498].split(",")[0])
    _refused(capsys, _write(tmp_path, lines), tmp_path, "time_s is not increasing at row 501")


def test_nan_empty_and_text_cells(tmp_path, capsys, trip):
    k = _column(trip, "acc_bottom_m_s2")
    _refused(capsys, _write(tmp_path, _edit(trip, 300, k, "nan")), tmp_path, "row 301", "'acc_bottom_m_s2'",
             "allowed a finite number")
    _refused(capsys, _write(tmp_path, _edit(trip, 301, k, "")), tmp_path, "row 302", "is empty")
    _refused(capsys, _write(tmp_path, _edit(trip, 302, k, "0.1g")), tmp_path, "row 303", "'0.1g' is not a number")
    short = list(trip)
    short[303] = ",".join(short[303].split(",")[:-1])
    _refused(capsys, _write(tmp_path, short), tmp_path, "row 304 has 11 cells, the header 12")


def test_rate_below_200_hz_and_uneven_sampling(tmp_path, capsys, trip):
    _refused(capsys, _write(tmp_path, [trip[0]] + trip[1::10]), tmp_path, "sampled at 100 Hz",
             "at least 200 Hz")
    rows = [trip[0]] + trip[1:1001] + trip[1003:]  # two samples dropped: one 3 ms interval
    _refused(capsys, _write(tmp_path, rows), tmp_path, "not uniform", "resample")


def test_currents_out_of_range_and_strokes_in_millimetres(tmp_path, capsys, trip):
    k = _column(trip, "current_2_A")
    _refused(capsys, _write(tmp_path, _edit(trip, 40, k, "1.5")), tmp_path, "row 41", "'current_2_A' = 1.5 A",
             "[0, 1] A")
    s = _column(trip, "stroke_3_m")
    mm = [trip[0]] + [_edit([line], 0, s, f"{1e3 * float(line.split(',')[s]):.4f}")[0] for line in trip[1:]]
    _refused(capsys, _write(tmp_path, mm), tmp_path, "'stroke_3_m'", "beyond the shoe's travel", "metres")


# --------------------------------------------------------------------------- units and plausibility
@pytest.mark.slow
@pytest.mark.parametrize("factor, needle", [(1000.0, "mm/s^2"), (1 / 9.80665 / 100, "not in g")])
def test_accelerations_in_the_wrong_unit_warn(tmp_path, capsys, trip, factor, needle):
    cols = [_column(trip, "acc_top_m_s2"), _column(trip, "acc_bottom_m_s2")]
    rows = [trip[0]]
    for line in trip[1:]:
        cells = line.split(",")
        for c in cols:
            cells[c] = f"{float(cells[c]) * factor:.8g}"
        rows.append(",".join(cells))
    assert _diagnose(_write(tmp_path, rows), tmp_path) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and needle in err and "Traceback" not in err


def test_a_record_shorter_than_the_shoe_spacing(tmp_path, capsys, trip):
    # The first 1.5 s: the container climbs ~1.1 m from rest, less than l_h1 + l_h2 = 8 m.
    _refused(capsys, _write(tmp_path, trip[:1501]), tmp_path, "travels", "shoe spacing (8 m")


def test_position_disagreeing_with_the_configs_motion(tmp_path, capsys, trip, toml):
    cfg = toml((EXAMPLE / "plant.toml").read_text() + '\n[scenario]\nprofile = "constant"\nspeed = 9.0\n'
               'duration = 24.0\n')
    path = _write(tmp_path, trip)
    assert main(["diagnose", str(path), "--config", str(cfg), "--out", str(tmp_path / "out")]) == 2
    line = one_line_error(capsys)
    assert "position_m disagrees with the config's hoisting cycle" in line and "allowed within 0.1 m" in line


def test_position_going_down(tmp_path, capsys, trip):
    k = _column(trip, "position_m")
    _refused(capsys, _write(tmp_path, _edit(trip, 2000, k, "-3.0")), tmp_path, "position_m goes down at row 2001",
             "-3 m after 1.996 m")


# --------------------------------------------------------------------------- friendly files
@pytest.mark.slow
def test_a_spreadsheets_byte_order_mark_and_crlf_are_read(tmp_path, capsys, trip):
    data = ("\ufeff" + "\r\n".join(trip) + "\r\n").encode("utf-8")
    assert _diagnose(_write(tmp_path, [], data=data), tmp_path, "--json") == 0
    assert (tmp_path / "out" / "faults.toml").is_file()


@pytest.mark.slow
def test_relative_paths_from_another_folder(tmp_path, monkeypatch, capsys, trip):
    (tmp_path / "data").mkdir()
    _write(tmp_path / "data", trip, "trip.csv")
    (tmp_path / "data" / "plant.toml").write_text((EXAMPLE / "plant.toml").read_text())
    work = tmp_path / "elsewhere"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["diagnose", "../data/trip.csv", "--config", "../data/plant.toml", "--out", "results",
                 "--no-resimulate"]) == 0
    assert (work / "results" / "faults.toml").is_file() and (work / "results" / "diagnosis.png").is_file()


def test_a_huge_file_is_refused_before_it_is_read(tmp_path, capsys, monkeypatch, trip):
    path = _write(tmp_path, trip)
    monkeypatch.setattr(record_module, "MAX_BYTES", 1000)
    line = _refused(capsys, path, tmp_path, "is too large", "MB")
    assert "split the trip or resample it" in line


# --------------------------------------------------------------------------- outputs
def test_out_is_checked_before_the_work(tmp_path, capsys, trip, monkeypatch):
    path = _write(tmp_path, trip)
    (tmp_path / "FILE").write_text("x")

    def read_record(*args, **kwargs):
        raise AssertionError("the record was read before --out was checked")

    monkeypatch.setattr(record_module, "read_record", read_record)  # the work starts by reading the record
    assert main(["diagnose", str(path), "--out", str(tmp_path / "FILE")]) == 2
    assert "is a file" in one_line_error(capsys)


def test_a_full_disk_for_the_outputs_is_one_line(tmp_path, capsys, monkeypatch, trip):
    from hoist_mj import io_safe

    path = _write(tmp_path, trip)
    real = os.replace

    def full(src, dst):
        if str(dst).endswith(".toml"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(io_safe.os, "replace", full)
    assert _diagnose(path, tmp_path) == 2
    line = one_line_error(capsys)
    assert "No space left on device" in line and "faults.toml" in line
    assert not list((tmp_path / "out").glob(".*tmp*"))  # no temporary left behind


@pytest.mark.slow
def test_ctrl_c_stops_diagnose_cleanly(tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "hoist_mj.cli", "diagnose", str(EXAMPLE / "trip.csv"),
                             "--config", str(EXAMPLE / "plant.toml"), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(4.0)  # past the imports, into the reading or the diagnosis (which takes longer)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    if proc.returncode == 0 or (proc.returncode == -signal.SIGINT and "Wrote " in stdout and not stderr):
        # Finished before the signal (an idle machine), or the signal came while the interpreter was
        # exiting after the outputs were written: Python then dies of SIGINT (a shell reads 130).
        pytest.skip("the diagnosis finished before the signal")
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    for f in out.glob("*"):
        assert not f.name.startswith("."), f"a temporary was left: {f}"
    if (out / "diagnosis.json").exists():
        import json
        json.loads((out / "diagnosis.json").read_text())  # whole, never truncated


# --------------------------------------------------------------------------- identify
def test_identify_refuses_bad_parameters_and_fault_files(tmp_path, capsys, toml, trip):
    path = _write(tmp_path, trip)
    faults = EXAMPLE / "true_faults.toml"
    for params, needle in (("m,mass", "'mass' is not a parameter identify fits"), ("m,m", "names a parameter twice"),
                           (",", "names no parameter"), ("l_h1", "'l_h1' is not a parameter")):
        assert main(["identify", str(path), "--faults", str(faults), "--params", params, "--out",
                     str(tmp_path / "i")]) == 2
        assert needle in one_line_error(capsys)
    empty = toml("faults = []\n", "none.toml")
    assert main(["identify", str(path), "--faults", str(empty), "--out", str(tmp_path / "i")]) == 2
    assert "holds no fault" in one_line_error(capsys)
    assert main(["identify", str(path), "--faults", str(tmp_path / "missing.toml"), "--out",
                 str(tmp_path / "i")]) == 2
    assert "no such file" in one_line_error(capsys)


def test_a_record_of_a_standing_container(tmp_path, capsys, trip):
    k = _column(trip, "position_m")
    still = [trip[0]] + [_edit([line], 0, k, "0")[0] for line in trip[1:]]
    _refused(capsys, _write(tmp_path, still), tmp_path, "travels 0 m", "shoe spacing")


def test_the_diagnosis_api_refuses_a_bad_damper_assumption(trip, tmp_path):
    from hoist_mj.errors import ParameterError
    from hoist_mj.model.config_io import load_config
    from hoist_mj.studies.diagnosis import diagnose

    rec = read_record(_write(tmp_path, trip)).without("currents")
    with pytest.raises(ParameterError, match="--dampers 'sometimes' is invalid"):
        diagnose(rec, load_config(EXAMPLE / "plant.toml"), dampers="sometimes")
    assert np.isfinite(rec.dt)
