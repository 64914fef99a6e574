"""What every ``hoist-mj`` command shares: the common arguments, the config and the output folder, the
controller lists, warnings and ``--strict``.  Every command module imports these from here (never from
:mod:`hoist_mj.cli.main`, which imports the commands)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import check_out_dir, check_out_file, dumps
from hoist_mj.model.config_io import load_config
from hoist_mj.sim.plants import PLANTS


def common_args(p: argparse.ArgumentParser, out_default: str) -> None:
    p.add_argument("--config", metavar="FILE", help="TOML file overriding the built-in defaults")
    p.add_argument("--out", metavar="DIR", default=out_default, help=f"output folder (default: {out_default})")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of tables")


def load_args_config(args):
    return load_config(args.config)


def out_dir(args) -> Path:
    """The ``--out`` folder, created and checked writable before any work starts."""
    return check_out_dir(args.out, "--out")


def rerun_path(args) -> Path | None:
    """The ``--rerun`` file, checked (a .rrd name in a writable folder) before any work starts."""
    if args.rerun is None:
        return None
    from hoist_mj.views.recording import check_exaggeration
    check_exaggeration(args.exaggeration)
    return check_out_file(args.rerun, "--rerun", (".rrd",))


def dump(obj) -> str:
    return dumps(obj)


#: Exit status of a run that finished but whose events carry warnings, under ``--strict``.
EXIT_WARNINGS = 3
#: Exit status after Ctrl-C: a shell's 128 + SIGINT (2), what it reports for a process SIGINT killed.
EXIT_INTERRUPTED = 130


def warn(args, warnings: list[str]) -> int:
    """Print each warning as one ``warning:`` line on stderr; the exit status they mean (0, or 3 under --strict)."""
    for w in warnings:
        print(f"hoist-mj {args.command}: warning: {w}", file=sys.stderr)
    return EXIT_WARNINGS if warnings and getattr(args, "strict", False) else 0


def strict_arg(p) -> None:
    p.add_argument("--strict", action="store_true",
                   help=f"exit with status {EXIT_WARNINGS} if a run warns (contact lost, end stop hit, energy runaway, "
                        "reductions undefined against a baseline at rest)")


def controller_names(text: str | None, flag: str) -> list[str]:
    """The controllers of a comma-separated list (``None``: all of them); an empty list or name is refused."""
    from controllers import NAMES, check_names
    if text is None:
        return list(NAMES)
    names = [n.strip() for n in text.split(",")]
    if not any(names):
        raise ParameterError(f"{flag} {text!r} names no controller: allowed a comma-separated list of "
                             f"{', '.join(NAMES)} (or leave {flag} out for all of them)")
    if not all(names):
        raise ParameterError(f"{flag} {text!r} has an empty name between commas: allowed a comma-separated list of "
                             f"{', '.join(NAMES)}")
    return check_names(names)


def one_controller(text: str, command: str) -> str:
    """The one controller ``command`` runs (``--controller NAME``)."""
    from controllers import NAMES, check_names
    if "," in text:
        raise ParameterError(f"--controller {text!r}: {command} runs one controller; allowed one of "
                             f"{', '.join(NAMES)} (to run several, use: hoist-mj compare --controllers {text})")
    if not text.strip():
        raise ParameterError(f"--controller {text!r} is empty: allowed one of {', '.join(NAMES)}")
    return check_names([text.strip()])[0]


def rerun_arg(p) -> None:
    p.add_argument("--rerun", metavar="FILE.rrd", help="also write a rerun recording of the run(s)")
    p.add_argument("--exaggeration", type=float, default=50.0,
                   help="lateral exaggeration of the 3D view in the recording (default 50; time series stay true)")


def plant_arg(p) -> None:
    p.add_argument("--plant", choices=PLANTS, default="prototype",
                   help="the MuJoCo prototype (default) or the analytic state-space model")
