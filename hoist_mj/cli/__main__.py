"""``python -m hoist_mj.cli``: the ``hoist-mj`` command."""

import sys

try:
    # A Ctrl-C while the package imports (numba, MuJoCo: a second or more) is an interruption, not a traceback.
    from hoist_mj.cli.main import main
except KeyboardInterrupt:
    print("hoist-mj: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
