"""The command line: user errors give one line and a non-zero exit."""

import ctypes.util
import json
import os
import subprocess
import sys

import pytest
from plants import ONE_ROW_FIT

from hoist_mj.cli.main import build_parser, main


def _run(*args):
    return subprocess.run([sys.executable, "-m", "hoist_mj.cli", *args], capture_output=True, text=True)


@pytest.mark.slow
def test_bad_config_gives_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[hoist]\nm = -5\n")
    r = _run("analytic", "--config", str(bad), "--out", str(tmp_path))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "HoistParams.m = -5.0 kg" in r.stderr
    assert "Traceback" not in r.stderr
    r = _run("analytic", "--config", str(tmp_path / "missing.toml"))
    assert r.returncode == 2 and "no such file" in r.stderr


@pytest.mark.slow
def test_analytic_json_and_files(tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 3.0\n")
    assert main(["analytic", "--config", str(cfg), "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["modes"][0]["kind"] == "translation"
    assert {"rms", "mean", "max"} <= set(out["metrics"])
    assert (tmp_path / "fig03_displacement.png").stat().st_size > 10_000
    assert (tmp_path / "fig04_acceleration.png").stat().st_size > 10_000


@pytest.mark.slow
def test_damper_command_reports_inverse_error(tmp_path, capsys):
    assert main(["damper", "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["max_current_error_invertible"] < 1e-6
    assert out["max_force_error"] < 1e-6
    for name in ("fig09_damper_force_velocity.png", "fig10_damper_force_displacement.png",
                 "fig14_damper_inverse_check.png"):
        assert (tmp_path / name).is_file()


def test_parser_lists_subcommands():
    text = build_parser().format_help()
    for name in ("analytic", "damper"):
        assert name in text


@pytest.mark.slow
def test_unknown_controller_and_missing_grid_give_one_line(tmp_path):
    r = _run("simulate", "--controller", "magic", "--out", str(tmp_path))
    assert r.returncode == 2 and "unknown controller 'magic'" in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    r = _run("sweep", "--grid", str(tmp_path / "nope.toml"), "--out", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0


@pytest.mark.slow
def test_help_lists_every_subcommand():
    r = _run("--help")
    for name in ("validate", "compare", "simulate", "sensitivity", "sweep", "damper", "figures", "view", "render"):
        assert f"    {name}" in r.stdout


def test_simulate_writes_result_files(tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 2.0\n")
    rrd = tmp_path / "run.rrd"
    assert main(["simulate", "--controller", "skyhook", "--config", str(cfg), "--out", str(tmp_path),
                 "--rerun", str(rrd), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert m["rms"] > 0 and rrd.stat().st_size > 0
    for f in ("skyhook.npz", "skyhook.json", "skyhook.csv", "skyhook_metrics.json"):
        assert (tmp_path / f).is_file()


@pytest.mark.slow
def test_out_that_is_a_file_gives_one_line(tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    r = _run("damper", "--out", str(blocker / "sub"))
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0


# ------------------------------------------------- hostile input: one line, before the run
def _one_row(height: float | None = None, duration: float | None = None) -> str:
    """The one-row plant's config file (tests/plants.py), with another step height and duration."""
    text = ONE_ROW_FIT.read_text(encoding="utf-8")
    if height is not None:
        text = text.replace("height = 0.02 ", f"height = {height} ")
    if duration is not None:
        text = text.replace("duration = 8.0 ", f"duration = {duration} ")
    return text


# The command line with the simulation replaced by an exit: a check meant to come before the run fails
# (exit 1, "the run started") if the run is reached, whatever the machine's speed.
_NEVER_RUNS = ("import sys; from hoist_mj.sim import loop; "
               "loop.run = lambda *a, **k: sys.exit('the run started'); "
               "from hoist_mj.cli.main import main; sys.exit(main(sys.argv[1:]))")


def _run_without_the_run(*args):
    return subprocess.run([sys.executable, "-c", _NEVER_RUNS, *args], capture_output=True, text=True)


def _one_line(r, *needles):
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.strip().count("\n") == 0, r.stderr
    for n in needles:
        assert n in r.stderr, r.stderr


@pytest.mark.slow
def test_config_is_utf8_with_a_bom_whatever_the_locale(tmp_path):
    cfg = tmp_path / "bom.toml"
    cfg.write_bytes("\ufeff# m in kg, \u00b5 in a comment\n[hoist]\nm = 9000.0\n".encode())
    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0"}
    r = subprocess.run([sys.executable, "-m", "hoist_mj.cli", "analytic", "--config", str(cfg), "--out",
                        str(tmp_path / "o"), "--json"], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["modes"][0]["frequency_hz"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("content, needles", [
    (b"[hoist]\nm = 1\xff\n", ["not UTF-8"]),
    (b'[fault]\nheight = "0.02"\n', ["Step.height = '0.02' m is invalid: allowed a finite number"]),
    (b"[hoist]\nm = -5\n", ["HoistParams.m = -5.0 kg"]),
    (b"[hoist\n", ["not valid TOML"]),
])
def test_config_errors_name_the_file(tmp_path, content, needles):
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(content)
    r = _run("analytic", "--config", str(cfg), "--out", str(tmp_path / "o"))
    _one_line(r, str(cfg), *needles)
    assert "any finite number" not in r.stderr


@pytest.mark.slow
def test_config_folder_is_a_folder_not_a_missing_file(tmp_path):
    _one_line(_run("analytic", "--config", str(tmp_path), "--out", str(tmp_path / "o")), "is a folder")
    _one_line(_run("analytic", "--config", "", "--out", str(tmp_path / "o")), "empty path")


@pytest.mark.slow
@pytest.mark.parametrize("args, needles", [
    (["damper", "--seed", "-1"], ["--seed -1", ">= 0"]),
    (["simulate", "--controller", ""], ["--controller ''", "allowed one of"]),
    (["simulate", "--controller", "none,skyhook"], ["runs one controller", "compare --controllers none,skyhook"]),
    (["compare", "--controllers", ","], ["--controllers ','", "names no controller"]),
    (["compare", "--controllers", "none,,pid"], ["empty name"]),
    (["render", "--controller", "none,skyhook"], ["runs one controller"]),
])
def test_bad_arguments_are_refused_in_one_line(tmp_path, args, needles):
    _one_line(_run(*args, "--out", str(tmp_path / ("o.gif" if args[0] == "render" else "o"))), *needles)
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


@pytest.mark.parametrize("out, needles", [("", ["--out ''", "is empty"]), ("FILE", ["is a file"]),
                                          ("FILE/sub", ["part of the path is a file"])])
@pytest.mark.slow
def test_out_is_checked_before_the_run(tmp_path, out, needles):
    (tmp_path / "FILE").write_text("x")
    out = out.replace("FILE", str(tmp_path / "FILE"))
    _one_line(_run_without_the_run("simulate", "--out", out), *needles)  # refused before the run
    assert list(tmp_path.iterdir()) == [tmp_path / "FILE"]


@pytest.mark.slow
def test_rerun_folder_is_refused_before_the_run(tmp_path):
    out = tmp_path / "o"
    _one_line(_run("simulate", "--plant", "analytic", "--out", str(out), "--rerun", str(tmp_path)),
              f"--rerun {tmp_path}: is a folder")
    assert not out.exists() or not list(out.glob("*.npz"))


def test_results_are_written_before_the_recording(tmp_path, monkeypatch, capsys):
    """A recording that fails (full disk, ...) does not lose the run's own files."""
    from hoist_mj.errors import OutputError
    from hoist_mj.views import recording

    def broken(*a, **k):
        raise OutputError("run.rrd: cannot write: No space left on device")

    monkeypatch.setattr(recording, "write_recording", broken)
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 2.0\n")
    assert main(["simulate", "--plant", "analytic", "--controller", "none", "--config", str(cfg), "--out",
                 str(tmp_path / "o"), "--rerun", str(tmp_path / "run.rrd")]) == 2
    assert "No space left" in capsys.readouterr().err
    for f in ("none.npz", "none.json", "none.csv", "none_metrics.json"):
        assert (tmp_path / "o" / f).is_file()


@pytest.mark.slow
def test_view_refuses_what_is_not_a_recording(tmp_path):
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    _one_line(_run("view", str(empty)), "not a rerun recording", "empty")
    text = tmp_path / "notes.rrd"
    text.write_text("hello")
    _one_line(_run("view", str(text)), "not a rerun recording")
    _one_line(_run("view", str(tmp_path)), "is a folder")


@pytest.mark.slow
def test_export_model_refuses_a_folder_in_one_line(tmp_path):
    _one_line(_run("export-model", "--out", str(tmp_path)), "is a folder")


@pytest.mark.slow
def test_metrics_json_is_strict(tmp_path):
    cfg = tmp_path / "short.toml"
    # The one-row plant, too short to settle: settling_time is undefined (NaN).
    cfg.write_text(_one_row(duration=1.5), encoding="utf-8")
    r = _run("simulate", "--plant", "analytic", "--controller", "none", "--config", str(cfg), "--out",
             str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr

    def refuse(token):
        raise AssertionError(f"bare {token} in JSON")

    printed = json.loads(r.stdout, parse_constant=refuse)
    written = json.loads((tmp_path / "none_metrics.json").read_text(), parse_constant=refuse)
    assert printed["settling_time"] is None and written == printed
    json.loads((tmp_path / "none.json").read_text(), parse_constant=refuse)


# ------------------------------------------------- OpenGL backends: one line from render
def _render(tmp_path, gl, drop_display=True):
    env = {k: v for k, v in os.environ.items() if not (drop_display and k in ("DISPLAY", "WAYLAND_DISPLAY"))}
    env["MUJOCO_GL"] = gl
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 1.0\n")
    return subprocess.run([sys.executable, "-m", "hoist_mj.cli", "render", "--config", str(cfg), "--out",
                           str(tmp_path / "a.gif"), "--width", "64", "--height", "48"],
                          capture_output=True, text=True, env=env)


@pytest.mark.slow
def test_render_with_an_unknown_gl_backend_is_one_line(tmp_path):
    _one_line(_render(tmp_path, "bogus"), "MUJOCO_GL='bogus'", "allowed egl")


@pytest.mark.slow
@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None, reason="OSMesa is installed here")
def test_render_with_osmesa_missing_is_one_line(tmp_path):
    _one_line(_render(tmp_path, "osmesa"), "MUJOCO_GL='osmesa'", "OSMesa")


@pytest.mark.slow
def test_render_with_glx_and_no_display_is_one_line(tmp_path):
    r = _render(tmp_path, "glx")
    _one_line(r, "MUJOCO_GL='glx'", "needs an X display")
    assert not (tmp_path / "a.gif").exists()


@pytest.mark.slow
def test_commands_that_do_not_render_ignore_a_broken_gl_backend(tmp_path):
    env = {**os.environ, "MUJOCO_GL": "bogus"}
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 2.0\n")
    r = subprocess.run([sys.executable, "-m", "hoist_mj.cli", "simulate", "--controller", "none", "--config",
                        str(cfg), "--out", str(tmp_path)], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_a_run_too_short_for_the_metrics_is_refused_before_it_runs(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 1.0\n")
    for cmd in ("simulate", "compare"):
        _one_line(_run(cmd, "--config", str(cfg), "--out", str(tmp_path / cmd)), "the post-passage window starts")
        assert not list((tmp_path / cmd).glob("*.npz"))


# ------------------------------------------------- events on every surface
@pytest.fixture(scope="module")
def lifting_step(tmp_path_factory):
    """A 40 mm step away from the rollers on the one-row plant (tests/plants.py): shoe 3 leaves its guide at
    0.507 s for 19 ms (measured), shoe 1 at 1.39 s."""
    cfg = tmp_path_factory.mktemp("cfg") / "lift.toml"
    cfg.write_text(_one_row(height=-0.04, duration=2.0), encoding="utf-8")
    return cfg


def _warnings_on_stderr(r, command):
    lines = [x for x in r.stderr.splitlines() if x.startswith(f"hoist-mj {command}: warning: ")]
    assert lines and len(lines) == len(r.stderr.strip().splitlines()), r.stderr
    return lines


@pytest.mark.slow
def test_simulate_warns_of_contact_loss_and_strict_exits_3(tmp_path, lifting_step):
    r = _run("simulate", "--controller", "none", "--config", str(lifting_step), "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    lines = _warnings_on_stderr(r, "simulate")
    assert any("contact lost: shoe 3 off its guide from t = 0.50" in x for x in lines), lines
    m = json.loads(r.stdout)
    assert m["warnings"] == [x.split("warning: ", 1)[1] for x in lines]
    assert json.loads((tmp_path / "none_metrics.json").read_text())["warnings"] == m["warnings"]
    strict = _run("simulate", "--controller", "none", "--config", str(lifting_step), "--out", str(tmp_path),
                  "--strict")
    assert strict.returncode == 3 and _warnings_on_stderr(strict, "simulate") == lines


@pytest.mark.slow
def test_compare_marks_the_run_in_its_table_and_summary(tmp_path, lifting_step):
    r = _run("compare", "--controllers", "none", "--config", str(lifting_step), "--out", str(tmp_path), "--strict")
    assert r.returncode == 3, r.stderr
    assert all(x.startswith("hoist-mj compare: warning: none: ") for x in _warnings_on_stderr(r, "compare"))
    row = next(x for x in r.stdout.splitlines() if x.startswith("none"))
    assert row.startswith("none !") and row.endswith("contact lost")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["controllers"]["none"]["warnings"] and summary["warnings"][0].startswith("none: contact lost")


@pytest.mark.slow
def test_a_clean_run_prints_no_warning_and_strict_exits_0(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 2.0\n")
    r = _run("compare", "--controllers", "none", "--config", str(cfg), "--out", str(tmp_path), "--strict")
    assert r.returncode == 0 and r.stderr == ""
    row = next(x for x in r.stdout.splitlines() if x.startswith("none"))
    assert "!" not in row and row.endswith("-")
    assert json.loads((tmp_path / "summary.json").read_text())["warnings"] == []


@pytest.mark.slow
def test_validate_warns_per_model_and_writes_the_warnings(tmp_path, lifting_step):
    r = _run("validate", "--config", str(lifting_step), "--out", str(tmp_path), "--strict")
    lines = _warnings_on_stderr(r, "validate")
    assert any("warning: prototype: contact lost: shoe 3" in x for x in lines)
    assert any("warning: analytic: contact lost" in x for x in lines)
    report = json.loads((tmp_path / "validation.json").read_text())
    assert report["warnings"] == [x.split("warning: ", 1)[1] for x in lines]
    assert report["mujoco_warnings"] == {}
    assert r.returncode == (3 if report["pass"] else 1)


def test_validate_strict_exits_3_when_it_passes_with_warnings(tmp_path, monkeypatch, capsys):
    from hoist_mj.studies import validate

    report = {"pass": True, "warnings": ["prototype: contact lost: shoe 3 off its guide from t = 0.507 s for 0.019 s"]}
    from hoist_mj.views import validation_figures

    def fake_validation(cfg, out, keep_results=None):
        keep_results.update(analytic=None, prototype=None)
        return report

    monkeypatch.setattr(validate, "run_validation", fake_validation)
    monkeypatch.setattr(validation_figures, "write_figures", lambda report, analytic, prototype, out: [])
    assert main(["validate", "--out", str(tmp_path), "--json", "--strict"]) == 3
    assert main(["validate", "--out", str(tmp_path), "--json"]) == 0
    assert "warning: prototype: contact lost: shoe 3" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("command", ["sweep", "sensitivity", "figures", "validate", "damper"])
def test_every_folder_output_is_checked_before_anything(tmp_path, command):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    extra = ["--grid", str(tmp_path / "grid.toml")] if command == "sweep" else []
    _one_line(_run(command, *extra, "--out", str(blocker)), f"--out {blocker}: is a file")
    _one_line(_run(command, *extra, "--out", str(blocker / "a" / "b")), "a part of the path is a file")
    _one_line(_run(command, *extra, "--out", ""), "--out '' is empty")


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc (a folder nobody can write into)")
def test_an_unwritable_out_is_reported_before_the_run(tmp_path):
    _one_line(_run_without_the_run("simulate", "--out", "/proc/hoist-mj-out"),
              "--out /proc/hoist-mj-out: cannot create the folder")
    _one_line(_run_without_the_run("simulate", "--out", "/proc/self"), "--out /proc/self: cannot write into the folder")
