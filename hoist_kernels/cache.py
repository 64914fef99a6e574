"""numba's on-disk kernel cache, kept honest: one decorator for every kernel, and a guard against stale code.

Every compiled kernel of the project is declared with :func:`kernel_jit`
(``numba.njit`` with an explicit signature, ``cache=True``, no fastmath), so
it is compiled once on a machine and loaded from ``__pycache__`` by every
later process.

Why a guard.  numba invalidates a cached function when *its own* source file
changes, not when a function it calls from another file does (the callee's
machine code is linked into the caller's cache entry; numba documents this
limitation under "Cache invalidation").  Kernels here call across files (the
PID law calls the damper's inverse model), so :func:`check_sources` hashes the
text of every kernel module (``KERNEL_DIRS``) and, when the hash differs from
the one recorded next to the cache, deletes the cache entries of those
directories (wherever numba keeps them, :func:`cache_dirs`) before anything
is loaded.  It runs once, on the first import of :mod:`hoist_kernels` (which
every kernel module imports first).

When no cache directory is writable (numba then tries a per-user directory;
if that fails too it refuses ``cache=True``), kernels are compiled in memory
for the process instead: slower first runs, same results.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba

_ROOT = Path(__file__).resolve().parents[1]
#: Every directory holding kernel modules: this package, the laws', and the plants' and the hardware's.
#: A new kernel file in one of them is covered automatically; a new directory of kernels needs a line here.
KERNEL_DIRS = (_ROOT / "hoist_kernels", _ROOT / "controllers" / "kernels", _ROOT / "hoist_mj" / "kernels")
#: File in each cache directory holding the hash of the sources its entries came from.
STAMP_NAME = "kernel-sources.sha256"


def sources_hash(dirs=KERNEL_DIRS) -> str:
    """SHA-256 over the names and texts of every kernel module (``dirs/*.py``)."""
    h = hashlib.sha256()
    for folder in dirs:
        for path in sorted(Path(folder).glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def cache_dirs(folder: Path) -> list[Path]:
    """Every directory where numba may keep the cache of kernels defined in ``folder``.

    Under ``NUMBA_CACHE_DIR`` when it is set (numba then uses it first), next to
    the source (``__pycache__``), and numba's per-user directory (used when the
    source tree is not writable); named as numba's cache locators name them.
    """
    from numba.core import caching, config
    from numba.misc.appdirs import AppDirs

    sub = caching._CacheLocator.get_suitable_cache_subpath(str(Path(folder) / "any.py"))
    out = [Path(config.CACHE_DIR) / sub] if config.CACHE_DIR else []
    return out + [Path(folder) / "__pycache__", Path(AppDirs(appname="numba", appauthor=False).user_cache_dir) / sub]


def check_sources(dirs=KERNEL_DIRS) -> bool:
    """Drop the cached kernels of ``dirs`` where they were compiled from other kernel sources; True if any dropped.

    Each cache directory keeps the hash of the sources its entries came from
    (``STAMP_NAME``); a directory without one is dropped too, unless it holds
    no entry (a fresh checkout: the stamp is written before numba fills it).
    """
    now = sources_hash(dirs)
    dropped = False
    for folder in dirs:
        places = cache_dirs(folder)
        for where in places:
            stamp = where / STAMP_NAME
            try:
                if stamp.read_text() == now:
                    continue
            except OSError:
                pass
            for entry in where.glob("*.nb[ci]"):
                try:
                    entry.unlink()
                    dropped = True
                except OSError:  # another process got there first, or a read-only tree
                    pass
            try:
                if where is not places[-1]:  # numba makes the per-user one only when it needs it
                    where.mkdir(parents=True, exist_ok=True)
                if where.is_dir():
                    stamp.write_text(now)
            except OSError:  # not writable: numba will not cache there either
                pass
    return dropped


def kernel_jit(signature):
    """``numba.njit(signature, cache=True)``, compiled in memory when no cache directory is writable."""
    def decorate(fn):
        try:
            return numba.njit(signature, cache=True)(fn)
        except RuntimeError as exc:  # "cannot cache function ...: no locator available"
            if "no locator available" not in str(exc):
                raise
            return numba.njit(signature)(fn)
    return decorate
