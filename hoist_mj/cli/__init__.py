"""The ``hoist-mj`` command line."""

try:
    # The console script imports this package before it calls main(): a Ctrl-C while the command line's
    # modules load (numba, MuJoCo, scipy: seconds on a loaded machine) is an interruption, not a traceback.
    # Inside ctrl_c_noted a Ctrl-C that a destructor swallows (llvmlite's, while numba loads, print
    # "Exception ignored" and go on) is still noted, and stops the command here.
    from hoist_mj.interrupts import ctrl_c_noted, interrupted, is_disguised_interrupt

    with ctrl_c_noted():
        try:
            from hoist_mj.cli.main import main
        except Exception as exc:
            # ``import mujoco`` (a pybind11 module's init) turns a Ctrl-C into ImportError("initialization
            # failed"); any other error the Ctrl-C caused is its disguise too.
            if is_disguised_interrupt(exc):
                raise KeyboardInterrupt from exc
            raise
    if interrupted():
        raise KeyboardInterrupt
except KeyboardInterrupt:
    import sys

    print("hoist-mj: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

__all__ = ["main"]
