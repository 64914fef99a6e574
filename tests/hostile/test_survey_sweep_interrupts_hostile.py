"""Two known defects: survey hid its runs' warnings; a sweep recorded a Ctrl-C disguised as a TypeError as a
failed case and went on."""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.sim import loop
from hoist_mj.studies import sweep

ROOT = Path(__file__).resolve().parents[2]

#: A 0.5 mm x 20 mm bump: its crest lasts 1.9 ticks at 9 m/s, which a prototype run warns about (guide face
#: unresolved; tests/hostile/test_faces_short_faults.py).
SMALL_BUMP = """[scenario]
duration = 2.5
[[faults]]
kind = "bump"
height = 0.0005
length = 0.02
position = 8.5
"""


@pytest.mark.slow
def test_survey_prints_its_runs_warnings_and_strict_exits_3(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(SMALL_BUMP)
    args = ["survey", "--config", str(cfg), "--controllers", "none", "--plant", "prototype", "--out",
            str(tmp_path / "o")]
    assert main(args) == 0
    err = capsys.readouterr().err
    warned = [ln for ln in err.splitlines() if "hoist-mj survey: warning: none: guide face unresolved" in ln]
    assert len(warned) == 1 and "faults[0] (bump)" in warned[0]
    doc = json.loads((tmp_path / "o" / "survey.json").read_text())
    assert len(doc["warnings"]) == 1 and doc["warnings"][0].startswith("none: guide face unresolved")
    assert main([*args, "--strict"]) == 3
    assert main([*args, "--strict", "--json"]) == 3
    # Resolved: no warning, --strict exits 0.
    cfg.write_text(SMALL_BUMP.replace("0.0005", "0.005"))
    capsys.readouterr()
    assert main([*args, "--strict"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_ctrl_c_disguised_as_a_type_error_stops_the_sweep(tmp_path, monkeypatch):
    """pybind11 turns a KeyboardInterrupt raised while it converts MuJoCo's arguments into a TypeError: the
    serial sweep recorded the case as failed and went on to the next.  It must stop, interrupted."""
    calls = []

    def run(cfg, controller, plant_kind="prototype", **kw):
        calls.append(controller)
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the handler runs here
        except KeyboardInterrupt:
            raise TypeError("incompatible function arguments") from None
        raise AssertionError("Ctrl-C never arrived")

    monkeypatch.setattr(loop, "run", run)
    base = config_from_dict({"scenario": {"duration": 2.5}})
    cases = sweep.make_cases(base, {"hoist.m": [10_000.0, 12_000.0]}, ["none"], plant_kind="analytic")
    # Ctrl-C at its default, as a command started from a terminal has it (a background job ignores it).
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            sweep.run_sweep(cases, tmp_path / "out", sweep.ExecutorSpec(workers=1), show_progress=False)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the sweep put it back
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert len(calls) == 1  # the second case never started
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["status"] == "interrupted"
    assert not list((tmp_path / "out" / "cases").glob("*.json"))  # nothing recorded as failed


def test_a_type_error_without_ctrl_c_is_still_a_failed_case(tmp_path, monkeypatch):
    def run(cfg, controller, plant_kind="prototype", **kw):
        raise TypeError("a real bug in a case")

    monkeypatch.setattr(loop, "run", run)
    base = config_from_dict({"scenario": {"duration": 2.5}})
    cases = sweep.make_cases(base, {"hoist.m": [10_000.0]}, ["none"], plant_kind="analytic")
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        res = sweep.run_sweep(cases, tmp_path / "out", sweep.ExecutorSpec(workers=1), show_progress=False)
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert [r["status"] for r in res.records] == ["failed"] and "a real bug" in res.records[0]["error"]


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.5, 1.5])
def test_ctrl_c_while_the_console_script_imports_is_one_line(tmp_path, delay):
    """The console script imports hoist_mj.cli (every command's module: seconds on a loaded machine) before it
    calls main(): a Ctrl-C there was a KeyboardInterrupt traceback."""
    script = Path(sys.executable).with_name("hoist-mj")
    if not script.is_file():
        pytest.skip("no hoist-mj console script next to this Python")
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scenario]\nduration = 60.0\n")
    proc = subprocess.Popen([str(script), "simulate", "--config", str(cfg), "--out", str(tmp_path / "o")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr


# A Ctrl-C whose KeyboardInterrupt is raised inside a destructor is swallowed by Python ("Exception ignored
# in ...": llvmlite's ObjectRef.__del__ does this while numba loads): it must still stop the command.
_SWALLOWED = '''
import os, signal, sys, time


class Swallows:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGINT)  # the handler runs inside __del__: its KeyboardInterrupt is ignored
        time.sleep(0.05)


def swallow():
    Swallows()
'''


@pytest.mark.slow
@pytest.mark.parametrize("plant_kind", ["analytic", "prototype"])
def test_a_ctrl_c_a_destructor_swallows_stops_the_run_at_the_next_compiled_call(plant_kind):
    code = _SWALLOWED + f'''
import time
from hoist_mj.interrupts import ctrl_c_noted
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.sim import loop

cfg = config_from_dict({{"scenario": {{"duration": 600.0}}}})
loop.run(config_from_dict({{"scenario": {{"duration": 0.05}}}}), "none", plant_kind="{plant_kind}")  # kernels loaded
with ctrl_c_noted():
    swallow()
    t0 = time.perf_counter()
    try:
        loop.run(cfg, "none", plant_kind="{plant_kind}")
    except KeyboardInterrupt:
        print(f"stopped after {{time.perf_counter() - t0:.3f}} s")
        sys.exit(130)
print("ran to the end")
'''
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.returncode == 130, (proc.stdout, proc.stderr)
    assert "Exception ignored" in proc.stderr  # the interrupt was indeed swallowed where it landed
    assert float(proc.stdout.split()[2]) < 30.0  # at the next compiled call, not after 600 s of shaft


@pytest.mark.slow
def test_a_ctrl_c_a_destructor_swallows_during_a_command_exits_130_with_one_line():
    code = _SWALLOWED + '''
import contextlib
import importlib
cli_main = importlib.import_module("hoist_mj.cli.main")

def quiet_command(args):
    swallow()
    return 0

cli_main.COMMANDS["simulate"] = (quiet_command,) + cli_main.COMMANDS["simulate"][1:]
sys.exit(cli_main.main(["simulate"]))
'''
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.returncode == 130, (proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("hoist-mj")]
    assert lines == ["hoist-mj simulate: interrupted"], proc.stderr


# pybind11 turns a Ctrl-C that lands while an extension module initialises (``import mujoco`` runs
# ``mujoco._specs``' init) into ``ImportError: initialization failed`` caused by the KeyboardInterrupt: the
# console script printed "internal error" with a traceback and exited 1 (seen in CI, the 1.5 s case above).
def _disguised_import_error():
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as ki:
        try:
            raise ImportError("initialization failed") from ki
        except ImportError as exc:
            return exc


def test_an_import_error_caused_by_ctrl_c_is_a_disguised_interrupt_and_a_plain_one_is_not():
    from hoist_mj.interrupts import is_disguised_interrupt

    assert is_disguised_interrupt(_disguised_import_error())
    assert not is_disguised_interrupt(ImportError("initialization failed"))
    looped = ValueError("a chain that loops")
    looped.__context__ = TypeError("back")
    looped.__context__.__context__ = looped
    assert not is_disguised_interrupt(looped)  # ends, and says no


def test_a_command_whose_import_ctrl_c_disguised_exits_130_with_one_line(monkeypatch, capsys):
    cli_main = importlib.import_module("hoist_mj.cli.main")

    def command(args):
        raise _disguised_import_error()

    monkeypatch.setitem(cli_main.COMMANDS, "simulate", (command,) + cli_main.COMMANDS["simulate"][1:])
    assert cli_main.main(["simulate"]) == 130
    assert capsys.readouterr().err.splitlines() == ["hoist-mj simulate: interrupted"]


def test_a_plain_import_error_in_a_command_is_still_an_internal_error(monkeypatch, capsys):
    cli_main = importlib.import_module("hoist_mj.cli.main")

    def command(args):
        raise ImportError("a real missing module")

    monkeypatch.setitem(cli_main.COMMANDS, "simulate", (command,) + cli_main.COMMANDS["simulate"][1:])
    assert cli_main.main(["simulate"]) == 1
    err = capsys.readouterr().err
    assert "internal error" in err and "a real missing module" in err


_IMPORT_DISGUISED = '''
import sys


class CtrlCWhileImporting:
    """Stands for a Ctrl-C landing in a pybind11 module's init while the command line's modules load."""

    def find_spec(self, name, path=None, target=None):
        if name == "hoist_mj.cli.main":
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as ki:
                raise ImportError("initialization failed") from ki
        return None


sys.meta_path.insert(0, CtrlCWhileImporting())
import hoist_mj.cli  # noqa: E402
'''


def test_ctrl_c_disguised_while_the_console_script_imports_exits_130_with_one_line():
    proc = subprocess.run([sys.executable, "-c", _IMPORT_DISGUISED], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr.splitlines() == ["hoist-mj: interrupted"]


def test_a_ctrl_c_noted_in_an_earlier_block_does_not_end_a_later_command_run_with_ctrl_c_ignored(monkeypatch,
                                                                                                   capsys):
    """A process that had a Ctrl-C noted (a Python session, this suite) and then ignores SIGINT (a background
    job): the outermost block did not forget the old note, so every later command ended "interrupted"."""
    from hoist_mj.interrupts import ctrl_c_noted, interrupted

    cli_main = importlib.import_module("hoist_mj.cli.main")
    monkeypatch.setitem(cli_main.COMMANDS, "simulate", (lambda args: 0,) + cli_main.COMMANDS["simulate"][1:])
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt), ctrl_c_noted():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the handler runs here
        assert interrupted()  # the last block's Ctrl-C, as the console script reads it after its block
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        assert cli_main.main(["simulate"]) == 0
        assert not interrupted()
        signal.signal(signal.SIGINT, signal.default_int_handler)
        assert cli_main.main(["simulate"]) == 0
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert "interrupted" not in capsys.readouterr().err


def test_nested_blocks_keep_the_outer_note_and_put_the_handler_back():
    from hoist_mj.interrupts import ctrl_c_noted, interrupted, raise_if_noted

    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with ctrl_c_noted():
            outer = signal.getsignal(signal.SIGINT)
            assert outer is not signal.default_int_handler
            with pytest.raises(KeyboardInterrupt):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1.0)
            with ctrl_c_noted():  # an inner block (the sweep's, inside the command's) does not forget it
                assert interrupted() and signal.getsignal(signal.SIGINT) is outer
                with pytest.raises(KeyboardInterrupt):
                    raise_if_noted()
            assert signal.getsignal(signal.SIGINT) is outer
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        raise_if_noted()  # outside every block: nothing to raise
    finally:
        signal.signal(signal.SIGINT, inherited)



def _caused_by_ctrl_c(exc: BaseException) -> BaseException:
    exc.__cause__ = KeyboardInterrupt()
    return exc


def _ending_cases():
    from hoist_mj.errors import ParameterError

    return [
        (KeyboardInterrupt(), 130, ["hoist-mj simulate: interrupted"]),
        (_caused_by_ctrl_c(ImportError("initialization failed")), 130, ["hoist-mj simulate: interrupted"]),
        # A write the Ctrl-C cut short is the interruption, not a refusal or a bug.
        (_caused_by_ctrl_c(OSError(28, "No space left on device")), 130, ["hoist-mj simulate: interrupted"]),
        (_caused_by_ctrl_c(RuntimeError("half done")), 130, ["hoist-mj simulate: interrupted"]),
        (OSError(28, "No space left on device"), 2, ["hoist-mj simulate: error: [Errno 28] No space left on device"]),
        (ParameterError("--x 0 is invalid"), 2, ["hoist-mj simulate: error: --x 0 is invalid"]),
        (SystemExit(5), None, None),  # not an error of the command's: it goes through (argparse, --help)
        (RuntimeError("a bug"), 1, None),
    ]


@pytest.mark.parametrize("case", range(len(_ending_cases())),
                         ids=["ctrl-c", "disguised import", "disguised full disk", "disguised bug", "full disk",
                              "bad parameter", "exit", "bug"])
def test_the_command_lines_one_handler_sorts_every_ending(monkeypatch, capsys, case):
    raised, code, lines = _ending_cases()[case]
    cli_main = importlib.import_module("hoist_mj.cli.main")

    def command(args):
        raise raised

    monkeypatch.setitem(cli_main.COMMANDS, "simulate", (command,) + cli_main.COMMANDS["simulate"][1:])
    if isinstance(raised, SystemExit):
        with pytest.raises(SystemExit):
            cli_main.main(["simulate"])
        return
    assert cli_main.main(["simulate"]) == code
    err = capsys.readouterr().err
    if lines is not None:
        assert err.splitlines() == lines
    else:  # a bug: its one-line heading, then the traceback
        assert err.startswith("hoist-mj simulate: internal error, please report it") and "Traceback" in err
        assert "RuntimeError: a bug" in err


@pytest.mark.slow
def test_ctrl_c_twice_is_still_one_line_and_status_130(tmp_path):
    """An impatient user presses Ctrl-C again while the command stops: the second one may land after the
    command returned (the interpreter then exits by SIGINT, which a shell also reads as 130), never a
    traceback or a second message."""
    script = Path(sys.executable).with_name("hoist-mj")
    if not script.is_file():
        pytest.skip("no hoist-mj console script next to this Python")
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scenario]\nduration = 60.0\n")
    proc = subprocess.Popen([str(script), "simulate", "--config", str(cfg), "--out", str(tmp_path / "o")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(2.5)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.05)
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode in (130, -signal.SIGINT), stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith(": interrupted") and "Traceback" not in stderr, stderr
