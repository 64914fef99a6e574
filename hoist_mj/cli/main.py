"""The ``hoist-mj`` command line: the parser, the commands that run one study each, and the error policy.

Every subcommand that runs something takes ``--config FILE`` (TOML, see
``hoist_mj.model.params``) and ``--out DIR``; tables print for people, ``--json``
prints one JSON object for programs.  A user error (bad config value, missing
file, unknown controller) prints one line and exits with status 2, no
traceback.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from hoist_mj import __version__
from hoist_mj.cli import dataset_cmd, detectors_cmd, diagnose_cmd
from hoist_mj.cli.common import EXIT_INTERRUPTED
from hoist_mj.cli.common import common_args as _common
from hoist_mj.cli.common import controller_names as _controller_names
from hoist_mj.cli.common import dump as _dump
from hoist_mj.cli.common import load_args_config as _config
from hoist_mj.cli.common import one_controller as _one_controller
from hoist_mj.cli.common import out_dir as _out_dir
from hoist_mj.cli.common import plant_arg as _plant_arg
from hoist_mj.cli.common import rerun_arg as _rerun_arg
from hoist_mj.cli.common import rerun_path as _rerun_path
from hoist_mj.cli.common import strict_arg as _strict_arg
from hoist_mj.cli.common import warn as _warn
from hoist_mj.errors import ParameterError, UserError
from hoist_mj.interrupts import ctrl_c_noted, interrupted, is_disguised_interrupt
from hoist_mj.io_safe import check_out_dir, check_out_file, write_json
from hoist_mj.progress import Progress


# --------------------------------------------------------------------------- analytic
def cmd_analytic(args) -> int:
    from hoist_mj.model.statespace import modal_summary
    from hoist_mj.sim.analytic import simulate
    from hoist_mj.studies.metrics import PAPER_TABLE5, check_window, summarize
    from hoist_mj.views import plots

    cfg = _config(args)
    check_window(cfg)
    out = _out_dir(args)
    res = simulate(cfg)
    res.save(out / "analytic.npz")
    m = summarize(res, cfg)
    modes = modal_summary(cfg.hoist)
    figs = [plots.displacement({"analytic": res}, cfg, out / "fig03_displacement.png"),
            plots.acceleration({"analytic": res}, cfg, out / "fig04_acceleration.png")]
    summary = {"modes": [{"frequency_hz": md.frequency_hz, "damping_ratio": md.damping_ratio, "kind": md.kind}
                         for md in modes],
               "metrics": m, "paper_no_control": PAPER_TABLE5["none"], "figures": [str(f) for f in figs]}
    write_json(out / "analytic_summary.json", summary)
    if args.json:
        print(_dump(summary))
        return 0
    print("Analytic model, no damper force, default scenario" if not args.config else
          f"Analytic model, no damper force, {args.config}")
    print("Natural frequencies:")
    for md in modes:
        print("  " + md.describe())
    p = PAPER_TABLE5["none"]
    print("Container acceleration after the last shoe passes the fault (m/s^2):")
    print(f"  {'':10s} {'RMS':>8s} {'mean':>8s} {'max':>8s}")
    print(f"  {'model':10s} {m['rms']:8.4f} {m['mean']:8.4f} {m['max']:8.4f}")
    print(f"  {'paper':10s} {p['rms']:8.4f} {p['mean']:8.4f} {p['max']:8.4f}")
    print(f"Wrote {out}/analytic.npz, analytic_summary.json and " + ", ".join(Path(f).name for f in figs))
    return 0


# --------------------------------------------------------------------------- damper
def cmd_damper(args) -> int:
    from hoist_mj.views import damper_report

    if args.seed < 0:
        raise ParameterError(f"--seed {args.seed} is invalid: allowed an integer >= 0")
    out = _out_dir(args)
    s = damper_report.run(out, seed=args.seed)
    write_json(out / "damper_check.json", s)
    if args.json:
        print(_dump(s))
        return 0
    print("MR damper: loops at 0, 0.2, ..., 1 A for a 50 mm / 2 Hz stroke (Figs 9-10);")
    print("inverse check: 20 mm / 1 Hz stroke, current ~ N(0, 0.3) clipped to [0, 1] A (Fig 14)")
    print(f"  largest current error where the force is invertible: {s['max_current_error_invertible']:.3e} A")
    print(f"  largest current error over all {s['samples']} samples: {s['max_current_error']:.3e} A "
          f"({s['non_invertible_samples']} samples where two currents give the same force)")
    print(f"  largest force error of the recovered current: {s['max_force_error']:.3e} N")
    print("Wrote " + ", ".join(s["figures"]))
    return 0


# --------------------------------------------------------------------------- compare / simulate
def cmd_compare(args) -> int:
    from hoist_mj.studies.compare import compare, format_table
    from hoist_mj.studies.metrics import check_window

    cfg = _config(args)
    check_window(cfg)
    names = _controller_names(args.controllers, "--controllers")
    out = _out_dir(args)
    rerun = _rerun_path(args)
    bar = Progress(f"compare ({args.plant})", enabled=not args.json)
    summary, results = compare(cfg, out, names, plant_kind=args.plant, progress=bar)
    bar.close()
    from hoist_mj.views.compare_figures import write_figures

    summary["figures"] = [str(p) for p in write_figures(results, cfg, out)]
    if rerun:
        from hoist_mj.views.recording import write_recording
        summary["recording"] = str(write_recording(results, cfg, rerun, args.exaggeration))
    status = _warn(args, summary["warnings"])
    if args.json:
        print(_dump(summary))
        return status
    print(f"Container acceleration after the last shoe passes the fault (m/s^2), {args.plant} plant:")
    print(format_table(summary))
    print(f"Wrote {args.out}/summary.json, one .npz/.json per controller and the figures.")
    return status


def cmd_simulate(args) -> int:
    from hoist_mj.sim import loop
    from hoist_mj.sim.events import run_warnings
    from hoist_mj.studies.metrics import check_window, summarize

    cfg = _config(args)
    check_window(cfg)
    name = _one_controller(args.controller, "simulate")
    out = _out_dir(args)
    rerun = _rerun_path(args)
    record = diagnose_cmd.record_path(args)
    bar = Progress(f"simulate {name} ({args.plant})", enabled=not args.json)
    res = loop.run(cfg, name, plant_kind=args.plant, progress=bar)
    bar.close()
    # The run's own files first: a failing recording must not lose them.
    res.save(out / f"{name}.npz")
    res.to_csv(out / f"{name}.csv")
    diagnose_cmd.write_run_record(record, res, cfg)
    m = summarize(res, cfg)
    m["warnings"] = run_warnings(res.meta)
    if record is not None:
        m["record"] = str(record)
    write_json(out / f"{name}_metrics.json", m)
    if rerun:
        from hoist_mj.views.recording import write_recording
        write_recording({name: res}, cfg, rerun, args.exaggeration)
    status = _warn(args, m["warnings"])
    if args.json:
        print(_dump(m))
        return status
    print(f"{name} on the {args.plant} plant: RMS {m['rms']:.4f}, mean {m['mean']:.4f}, max {m['max']:.4f} m/s^2 "
          f"(impact peak {m['impact_peak']:.4f} m/s^2)")
    print(f"Wrote {out}/{name}.npz, {name}.csv, {name}_metrics.json" + (f" and {args.rerun}" if args.rerun else "")
          + (f"; the record {record}" if record is not None else ""))
    return status


def _compare_args(p) -> None:
    _plant_arg(p)
    _rerun_arg(p)
    _strict_arg(p)
    p.add_argument("--controllers", metavar="A,B,...", help="comma-separated subset (default: all)")


def _simulate_args(p) -> None:
    _plant_arg(p)
    _rerun_arg(p)
    _strict_arg(p)
    diagnose_cmd.add_record_argument(p)
    p.add_argument("--controller", metavar="NAME", default="fuzzy_skyhook", help="controller (default: fuzzy_skyhook)")


def cmd_validate(args) -> int:
    from hoist_mj.studies.validate import run_validation

    cfg = _config(args)
    out = _out_dir(args)
    rerun = _rerun_path(args)
    runs: dict = {}
    report = run_validation(cfg, out, keep_results=runs)
    from hoist_mj.views.validation_figures import write_figures

    report["figures"] = [p.name for p in write_figures(report, runs["analytic"], runs["prototype"], out)]
    if rerun:
        from hoist_mj.views.recording import write_recording
        report["recording"] = str(write_recording(runs, cfg, rerun, args.exaggeration))
    warned = _warn(args, report["warnings"])
    status = 1 if not report["pass"] else warned  # a failed validation is 1 whatever --strict says
    if args.json:
        print(_dump(report))
        return status
    print("Prototype (MuJoCo) against the analytic model, no damper force:")
    print(f"  {'signal':13s} {'NRMSE':>8s} {'peak err':>9s} {'f analytic':>11s} {'f prototype':>12s}  target met")
    def pct(v, width):
        return f"{'n/a':>{width}s} " if v is None else f"{100 * v:{width}.2f}%"

    def hz(v, width):
        return f"{'n/a':>{width}s}   " if v is None else f"{v:{width}.4f} Hz"

    for key in ("displacement", "acceleration"):
        r = report[key]
        print(f"  {key:13s} {pct(r['nrmse'], 7)} {pct(r['peak_error'], 8)} {hz(r['freq_analytic_hz'], 9)} "
              f"{hz(r['freq_prototype_hz'], 10)}  {'yes' if r['pass'] else 'NO'}")
    print(f"  contact lost: {report['contact_lost']}; lowest roller contact force {report['min_roller_force_n']:.0f} N"
          f" (rim bounces <= 5 ms: {len(report['rim_bounces'])})")
    print(f"Wrote {args.out}/validation.json, displacement.png, acceleration.png")
    return status


def _validate_args(p) -> None:
    _rerun_arg(p)
    _strict_arg(p)


def cmd_render(args) -> int:
    from hoist_mj.views.gl import import_mujoco_for_render

    # MuJoCo picks its GL backend when it is first imported: choose an
    # offscreen one (EGL, or what the user set, e.g. MUJOCO_GL=osmesa) first.
    import_mujoco_for_render()
    from hoist_mj.views.render import render

    cfg = _config(args)
    names = (_controller_names(args.controllers, "--controllers") if args.controllers
             else [_one_controller(args.controller, "render")])
    default = Path("out/render") / f"{'_vs_'.join(names)}.mp4"
    out = check_out_file(default if args.out is None else args.out, "--out", (".gif", ".mp4"))
    bar = Progress(f"render {','.join(names)}", enabled=not args.json)
    info = render(cfg, out, controllers=tuple(names), fps=args.fps, exaggeration=args.exaggeration,
                  width=args.width, height=args.height, camera=args.camera, progress=bar)
    bar.close()
    if args.json:
        print(_dump(info))
        return 0
    if info["note"]:
        print(info["note"])
    print(f"Wrote {info['file']}: {info['frames']} frames at {info['fps']:g} fps, "
          f"t = {info['t_start_s']:.2f}-{info['t_end_s']:.2f} s, {' | '.join(info['controllers'])}, "
          f"camera {info['camera']}, lateral motion x{info['exaggeration']:g}")
    return 0


def _render_args(p) -> None:
    # render writes one file, so --out (or --file) names it (the other commands' --out is a folder).
    p.add_argument("--config", metavar="FILE", help="TOML file overriding the built-in defaults")
    p.add_argument("--out", "--file", dest="out", metavar="FILE",
                   help="animation file, .mp4 or .gif (default: out/render/<controllers>.mp4)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--controller", metavar="NAME", default="fuzzy_skyhook", help="controller (default: fuzzy_skyhook)")
    p.add_argument("--controllers", metavar="A,B",
                   help="side by side, e.g. none,fuzzy_skyhook (overrides --controller)")
    p.add_argument("--camera", default="container", help="container (default) or shoe_1..shoe_4: follow that roller")
    p.add_argument("--fps", type=float, default=25.0, help="frames per second of simulated time (default 25)")
    p.add_argument("--exaggeration", type=float, default=None,
                   help="lateral exaggeration (default 30 for the container, 1 when following a shoe)")
    p.add_argument("--width", type=int, default=1280, help="frame width, px (default 1280)")
    p.add_argument("--height", type=int, default=720, help="frame height, px (default 720)")


def cmd_figures(args) -> int:
    from hoist_mj.cli.figures_cmd import cmd_figures
    return cmd_figures(args)


def cmd_sweep(args) -> int:
    from hoist_mj.cli.sweep_cmd import cmd_sweep
    return cmd_sweep(args)


def cmd_sensitivity(args) -> int:
    from hoist_mj.cli.sensitivity_cmd import cmd_sensitivity
    return cmd_sensitivity(args)


def _sweep_args(p) -> None:
    from hoist_mj.cli.sweep_cmd import add_sweep_arguments
    add_sweep_arguments(p)


def _sensitivity_args(p) -> None:
    from hoist_mj.cli.sensitivity_cmd import add_sensitivity_arguments
    add_sensitivity_arguments(p)


def cmd_view(args) -> int:
    import os
    import shutil
    import subprocess

    from hoist_mj.views.recording import check_recording

    path = check_recording(args.file)
    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform in (
        "darwin", "win32")
    viewer = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if has_display and Path(viewer).exists():
        return subprocess.call([viewer, str(path)])
    import rerun
    print(f"No display here, so the viewer cannot open. {path} is a rerun {rerun.__version__} recording; "
          f"on a machine with a screen run:\n  pip install rerun-sdk=={rerun.__version__} && rerun {path}\n"
          f"or open it in the web viewer (https://rerun.io/viewer, version {rerun.__version__}).")
    return 0


def cmd_benchmark(args) -> int:
    from hoist_mj.cli.benchmark_cmd import cmd_benchmark
    return cmd_benchmark(args)


def _benchmark_args(p) -> None:
    from hoist_mj.cli.benchmark_cmd import add_benchmark_arguments
    add_benchmark_arguments(p)


def cmd_export_model(args) -> int:
    from hoist_mj.sim.prototype_model import export_xml

    cfg = _config(args)
    path = export_xml(cfg, args.out)
    print(f"Wrote {path}: the MuJoCo model the prototype runs for this config "
          f"(open it with: python -m mujoco.viewer --mjcf {path})")
    from hoist_mj.sim.prototype_model import exported_hold
    hold = exported_hold(cfg)
    if hold is not None:
        print(f"Its curved guide faces are the prototype's boxes as placed at t = 0: stepped in plain MuJoCo the "
              f"container stays on its guides until t = {hold:.4g} s (the file says why)")
    return 0


def _export_args(p) -> None:
    p.epilog = ("Steps and gaps are fixed boxes: the file runs the whole scenario in plain MuJoCo.  A guide "
                "with a curved fault (bump, bend, ramp, random, profile) is a window in the prototype, rebuilt "
                "every control tick, which a file cannot hold: the file has its boxes as placed at t = 0 "
                "(lengthened while the rollers' paths stay on them) and the whole face as visual geoms, and "
                "says until when plain MuJoCo keeps the container on its guides.")
    p.add_argument("--config", metavar="FILE", help="TOML file overriding the built-in defaults")
    p.add_argument("--out", metavar="FILE", required=True, help="MJCF file to write (e.g. models/hoist.xml)")


def cmd_survey(args) -> int:
    from hoist_mj.studies.survey import check_bin_length, run_survey

    cfg = _config(args)
    names = _controller_names(args.controllers or "none,fuzzy_skyhook", "--controllers")
    check_bin_length(args.bin, cfg, "--bin")  # before the runs, named as the user wrote it
    _out_dir(args)
    bar = Progress(f"survey ({args.plant})", enabled=not args.json)
    title = f"Shaft survey: {args.config or 'default scenario'} ({args.plant})"
    survey = run_survey(cfg, args.out, names, plant_kind=args.plant, bin_length=args.bin, progress=bar)
    bar.close()
    from hoist_mj.views.survey_figure import plot

    doc = survey.doc
    doc["files"].append(str(plot(survey.table, names, cfg, Path(args.out) / "survey.png", title)))
    status = _warn(args, doc["warnings"])
    if args.json:
        print(_dump(doc))
        return status
    print(f"Peak lateral acceleration per {args.bin:g} m of shaft ({args.plant} plant):")
    print(f"  {'controller':16s} {'acceptable m':>12s} {'poor m':>7s} {'critical m':>10s}  worst (m/s^2 at m)  "
          f"peak roller force  run time")
    for n, c in doc["controllers"].items():
        m = c["metres_per_band"]
        print(f"  {n:16s} {m['acceptable']:12.1f} {m['poor']:7.1f} {m['critical']:10.1f}  "
              f"{c['worst_peak_acc_m_s2']:7.3f} at {c['worst_position_m']:6.1f}  {c['peak_roller_force_n']:10.0f} N"
              f"  {c['wall_time_s']:7.1f} s")
    print(f"Wrote {args.out}/survey.csv, survey.png, survey.json")
    return status


def _survey_args(p) -> None:
    _plant_arg(p)
    _strict_arg(p)
    p.add_argument("--controllers", metavar="A,B,...", help="comma-separated (default: none,fuzzy_skyhook)")
    p.add_argument("--bin", type=float, default=1.0, help="length of shaft per survey point, m (default 1)")


COMMANDS = {
    # name: (function, one-line help, default out dir (None: runs nothing), extra-arguments hook)
    "compare": (cmd_compare, "run every controller on the scenario: the paper's Table 5 (Figs 18-20)",
                "out/compare", _compare_args),
    "simulate": (cmd_simulate, "run one controller on the scenario and write its signals", "out/simulate",
                 _simulate_args),
    "validate": (cmd_validate, "cross-check the MuJoCo prototype against the analytic model (Figs 6-7)",
                 "out/validate", _validate_args),
    "sensitivity": (cmd_sensitivity, "one-at-a-time sensitivity of the first-impact peak (the paper's Fig 8)",
                    "out/sensitivity", _sensitivity_args),
    "sweep": (cmd_sweep, "run a grid of cases (parameters x controllers) locally or on a Dask cluster",
              "out/sweep", _sweep_args),
    "damper": (cmd_damper, "MR damper loops and the inverse-model check (Figs 9-10, 14)", "out/damper",
               lambda p: p.add_argument("--seed", type=int, default=0, help="random seed of the inverse check")),
    "figures": (cmd_figures, "regenerate every figure matching the paper's, with a Markdown gallery", "out/figures",
                _plant_arg),
    "view": (cmd_view, "open a rerun recording (.rrd) in the viewer, or say how to open it elsewhere", None,
             lambda p: p.add_argument("file", metavar="FILE.rrd", help="recording written with --rerun")),
    "render": (cmd_render, "render an animation of the container passing the fault (offscreen)", None,
               _render_args),
    "benchmark": (cmd_benchmark, "tune every controller with one budget, score it on held-out shafts (ideal and "
                  "realistic leaderboards)", "out/benchmark", _benchmark_args),
    "export-model": (cmd_export_model, "write the MuJoCo model (MJCF) the prototype runs for a config", None,
                     _export_args),
    "survey": (cmd_survey, "shaft survey: peak lateral acceleration and roller force per metre, per controller",
               "out/survey", _survey_args),
    "analytic": (cmd_analytic, "run the analytic state-space model on the scenario (Figs 3-4)", "out/analytic",
                 None),
    "diagnose": (diagnose_cmd.cmd_diagnose, "a measured trip's record in, the guide faults out (faults.toml, profiles)",
                 "out/diagnose", diagnose_cmd.add_diagnose_arguments),
    "identify": (diagnose_cmd.cmd_identify, "known faults, unknown plant: fit plant parameters to a record",
                 "out/identify", diagnose_cmd.add_identify_arguments),
    "dataset": (dataset_cmd.cmd_dataset, "build a labelled guide-fault dataset (Parquet) from a spec, locally or on "
                "Dask", "out/dataset", dataset_cmd.add_dataset_arguments),
    "detectors": (detectors_cmd.cmd_detectors, "score fault detectors on a dataset: fitted on train, leaderboards on "
                  "test and shift", "out/detectors", detectors_cmd.add_detectors_arguments),
}


class OneLineParser(argparse.ArgumentParser):
    """argparse with the project's error policy: a bad command line is one line naming the option, the value
    and what is allowed (argparse prints its usage block first; ``--help`` still shows it)."""

    _ALLOWED = {"invalid int value": "allowed: a whole number", "invalid float value": "allowed: a number"}

    def error(self, message: str):
        for kind, allowed in self._ALLOWED.items():
            if kind in message:
                message = f"{message} ({allowed})"
        self.exit(2, f"{self.prog}: error: {message}; `{self.prog} --help` lists the options\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="hoist-mj",
        description="Virtual prototype for semi-active MR-damper vibration control of a mine hoisting container.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (func, help_, out_default, extra) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if out_default is not None:  # commands that run something
            _common(p, out_default)
        if extra:
            extra(p)
        p.set_defaults(func=func)
    return parser


def main(argv=None) -> int:
    # Ctrl-C is noted as well as raised for the whole command: one that a destructor swallows (numba's
    # llvmlite objects print "Exception ignored" and go on) stops the run between compiled calls, or at
    # the end (hoist_mj/interrupts.py), instead of being lost.
    with ctrl_c_noted():
        return _run_command(argv)


def _run_command(argv) -> int:
    try:
        # Building the parser imports every command's module (scipy among them: seconds on a loaded machine).
        parser = build_parser()
    except (KeyboardInterrupt, Exception) as exc:
        if not is_disguised_interrupt(exc):
            raise
        return _interrupted("hoist-mj")
    args = parser.parse_args(argv)
    command = f"hoist-mj {args.command}"
    try:
        if COMMANDS[args.command][2] is not None:
            # Every command writing into an --out folder: a path that cannot be one is refused before anything.
            check_out_dir(args.out, "--out", create=False)
        if args.command != "render":
            # Only render needs OpenGL: a MUJOCO_GL this machine cannot load must not stop the others.
            from hoist_mj.views.gl import import_mujoco_without_gl
            import_mujoco_without_gl()
        code = args.func(args)
        if interrupted() and code != EXIT_INTERRUPTED:  # noted, and swallowed before the command could see it
            return _interrupted(command)
        return code
    except (KeyboardInterrupt, Exception) as exc:
        if is_disguised_interrupt(exc):
            # Ctrl-C, or an error the call it landed in made of it (``import mujoco``: ImportError).
            return _interrupted(command)
        if isinstance(exc, UserError | OSError):
            # The known family (hoist_mj.errors: the message says what to change), or the machine refused
            # (disk full, permission, a path that is a file): not a bug of ours.
            print(f"{command}: error: {exc}", file=sys.stderr)
            return 2
        # Anything else is a bug: show where it happened.
        print(f"{command}: internal error, please report it with the traceback below (hoist-mj {__version__})",
              file=sys.stderr)
        traceback.print_exc()
        return 1


def _interrupted(command: str) -> int:
    print(f"{command}: interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED

if __name__ == "__main__":
    sys.exit(main())
