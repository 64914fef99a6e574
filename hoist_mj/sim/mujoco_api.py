"""MuJoCo's C functions by address, for compiled loops that step a model without the Python bindings per call.

A compiled loop (``hoist_mj.kernels.prototype_loop``) calls ``mj_step1``,
``mj_step2``, ``mj_step``, ``mj_forwardSkip``, ``mj_checkAcc`` and ``mj_implicit`` through the addresses found
here, in the library the bindings loaded, and writes ``opt.disableflags``
through its address.  No numba here: the plant asks whether the compiled loop
is possible before anything imports numba.
"""

from __future__ import annotations

import ctypes
import sys
from functools import cache
from pathlib import Path

#: The MuJoCo functions the compiled loop calls.
FUNCTIONS = ("mj_step1", "mj_step2", "mj_step", "mj_forwardSkip", "mj_checkAcc", "mj_implicit")


def _library_path() -> Path | None:
    import mujoco

    folder = Path(mujoco.__file__).resolve().parent
    pattern = {"darwin": "libmujoco*.dylib", "win32": "mujoco*.dll"}.get(sys.platform, "libmujoco.so*")
    found = sorted(folder.glob(pattern))
    return found[0] if len(found) == 1 else None


@cache
def step_functions() -> dict[str, int] | None:
    """Addresses of :data:`FUNCTIONS` in the MuJoCo library the bindings use, or ``None`` if it cannot be reached.

    The library is the one shipped inside the ``mujoco`` package (loading it
    again by its path gives the library already loaded); its version must be
    the bindings' (``mj_version``), else ``None`` and the prototype runs on the
    Python engine.
    """
    import mujoco

    path = _library_path()
    if path is None:
        return None
    try:
        lib = ctypes.CDLL(str(path))
        lib.mj_version.restype = ctypes.c_int
        if lib.mj_version() != mujoco.mj_version():
            return None
        return {name: ctypes.cast(getattr(lib, name), ctypes.c_void_p).value for name in FUNCTIONS}
    except (OSError, AttributeError):
        return None


def disableflags_address(model) -> int:
    """Address of ``model.opt.disableflags`` inside the ``mjModel`` struct, or 0 when it cannot be found.

    The bindings give no address for an int field, so it is found by writing two
    distinct values through the bindings and looking for the one int32 word
    after ``opt.gravity`` (a float array of the same struct, whose address the
    bindings do give) that follows both; the flags are restored.
    """
    start = model.opt.gravity.ctypes.data
    n_words = 128
    words = (ctypes.c_int32 * n_words).from_address(start)
    old = model.opt.disableflags
    found = None
    try:
        for probe in (0x2A5A3C5, 0x1C3A5A2):
            model.opt.disableflags = probe
            hits = {i for i in range(n_words) if words[i] == probe}
            found = hits if found is None else found & hits
    finally:
        model.opt.disableflags = old
    if found is None or len(found) != 1:
        return 0
    return start + 4 * found.pop()
