"""Suite-wide guards; the layout of ``tests/``.

The folders mirror the packages: ``model/``, ``sim/``, ``controllers/``, ``kernels/`` (``hoist_kernels``
and ``hoist_mj.kernels``), ``studies/``, ``views/``, ``cli/``, ``envs/``; ``hostile/`` is the hostile-input
suite across all of them.  Here at the top: the shared helpers, imported by name from any folder
(``from plants import one_row_config``, ``from dataset_testing import write_spec``: pyproject.toml puts
``tests/`` on the path), and the tests of the top-level modules (``io_safe``, ``progress``, the
compatibility modules in ``test_compat.py``) and of the project as a whole (layers, names, README).
A test imports the module it tests by its real path (``hoist_mj.sim.loop``, not ``hoist_mj.cosim``).
Test file names are unique across folders (the folders are not packages).

``pytest -m "not slow"`` is the quick lane; CI runs every test.
"""

import signal

import pytest


@pytest.fixture(autouse=True)
def _ctrl_c_handler_is_left_as_found():
    # A test that leaves Ctrl-C ignored in this process makes every later subprocess start with it
    # ignored (Python keeps an inherited SIG_IGN), which silently breaks the interruption tests.
    before, mask = signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, [])
    yield
    after, mask_after = signal.getsignal(signal.SIGINT), signal.pthread_sigmask(signal.SIG_BLOCK, [])
    if after is not before:
        signal.signal(signal.SIGINT, before)
        pytest.fail(f"the test left the SIGINT handler changed: {before!r} -> {after!r}")
    if mask_after != mask:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        pytest.fail(f"the test left the signal mask changed: {sorted(mask)} -> {sorted(mask_after)}")
