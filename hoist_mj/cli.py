"""The ``hoist-mj`` command line.

Every subcommand that runs something takes ``--config FILE`` (TOML, see
``hoist_mj.params``) and ``--out DIR``; tables print for people, ``--json``
prints one JSON object for programs.  A user error (bad config value, missing
file, unknown controller) prints one line and exits with status 2, no
traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .params import load_config


class UserError(Exception):
    """An error in what the user asked for: reported in one line, exit status 2."""


def _common(p: argparse.ArgumentParser, out_default: str) -> None:
    p.add_argument("--config", metavar="FILE", help="TOML file overriding the built-in defaults")
    p.add_argument("--out", metavar="DIR", default=out_default, help=f"output folder (default: {out_default})")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of tables")


def _config(args):
    if args.config and not Path(args.config).is_file():
        raise UserError(f"--config {args.config}: no such file")
    return load_config(args.config)


def _dump(obj) -> str:
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(type(o))
    return json.dumps(obj, default=default)


# --------------------------------------------------------------------------- analytic
def cmd_analytic(args) -> int:
    from . import plots
    from .metrics import PAPER_TABLE5, summarize
    from .statespace import modal_summary, simulate

    cfg = _config(args)
    out = Path(args.out)
    res = simulate(cfg)
    out.mkdir(parents=True, exist_ok=True)
    res.save(out / "analytic.npz")
    m = summarize(res, cfg)
    modes = modal_summary(cfg.hoist)
    figs = [plots.displacement({"analytic": res}, cfg, out / "fig03_displacement.png"),
            plots.acceleration({"analytic": res}, cfg, out / "fig04_acceleration.png")]
    summary = {"modes": [{"frequency_hz": md.frequency_hz, "damping_ratio": md.damping_ratio, "kind": md.kind}
                         for md in modes],
               "metrics": m, "paper_no_control": PAPER_TABLE5["none"], "figures": [str(f) for f in figs]}
    (out / "analytic_summary.json").write_text(_dump(summary))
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
    from . import damper_report

    out = Path(args.out)
    s = damper_report.run(out, seed=args.seed)
    (out / "damper_check.json").write_text(_dump(s))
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


COMMANDS = {
    # name: (function, one-line help, default out dir, extra-arguments hook)
    "analytic": (cmd_analytic, "run the analytic state-space model on the scenario (Figs 3-4)", "out/analytic",
                 None),
    "damper": (cmd_damper, "MR damper loops and the inverse-model check (Figs 9-10, 14)", "out/damper",
               lambda p: p.add_argument("--seed", type=int, default=0, help="random seed of the inverse check")),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hoist-mj",
        description="Virtual prototype for semi-active MR-damper vibration control of a mine hoisting container.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (func, help_, out_default, extra) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        _common(p, out_default)
        if extra:
            extra(p)
        p.set_defaults(func=func)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (UserError, ValueError, FileNotFoundError) as exc:
        print(f"hoist-mj {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hoist-mj {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
