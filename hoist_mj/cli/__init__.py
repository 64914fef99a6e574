"""The ``hoist-mj`` command line."""

try:
    # The console script imports this package before it calls main(): a Ctrl-C while the command line's
    # modules load (numba, MuJoCo, scipy: seconds on a loaded machine) is an interruption, not a traceback.
    from hoist_mj.cli.main import main
except KeyboardInterrupt:
    import sys

    print("hoist-mj: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

__all__ = ["main"]
