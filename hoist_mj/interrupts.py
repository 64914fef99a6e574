"""Ctrl-C that a library call disguises: noted when it arrives, so a run's ``except Exception`` can tell.

pybind11 (converting MuJoCo's arguments) turns a ``KeyboardInterrupt`` raised inside the call into a
``TypeError``; a study that records a failing run as data (a sweep's case, a dataset's sample) would then
record the user's Ctrl-C as that run's failure and go on.  Inside :func:`ctrl_c_noted` the SIGINT handler
notes the signal before raising ``KeyboardInterrupt`` as usual, and :func:`reraise_if_interrupted` turns
the disguised error back into the interruption.  The sweep and the dataset engines both use it.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

_SEEN = {"ctrl_c": False, "active": False, "depth": 0}


@contextlib.contextmanager
def ctrl_c_noted() -> Iterator[None]:
    """For the block, Ctrl-C in this (main) thread is noted before it raises ``KeyboardInterrupt`` as usual.

    In another thread, or when SIGINT has someone else's handler (or is ignored: a background job), the
    handler is left as it is.  The outermost block forgets a Ctrl-C noted before it, whatever the handler:
    in a process that had one (a Python session, a test run) and now ignores SIGINT, the stale note made
    every later command end as interrupted."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def note(signum, frame):
        _SEEN["ctrl_c"] = True
        raise KeyboardInterrupt

    if _SEEN["depth"] == 0:
        _SEEN["ctrl_c"] = False
    install = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    was_active = _SEEN["active"]
    _SEEN["depth"] += 1
    if install:
        _SEEN["active"] = True
        signal.signal(signal.SIGINT, note)
    try:
        yield
    finally:
        _SEEN["depth"] -= 1
        if install:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            _SEEN["active"] = was_active


def raise_if_noted() -> None:
    """Raise ``KeyboardInterrupt`` if Ctrl-C was noted in the current :func:`ctrl_c_noted` block.

    For the places a long run passes often (between compiled calls): a Ctrl-C whose ``KeyboardInterrupt``
    was swallowed (raised inside a destructor, ``__del__``, where Python prints "Exception ignored" and
    goes on: llvmlite's do this while numba loads) stops the run there instead of being lost."""
    if _SEEN["active"] and _SEEN["ctrl_c"]:
        raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether Ctrl-C arrived inside the current (or the last) :func:`ctrl_c_noted` block."""
    return _SEEN["ctrl_c"]


def is_disguised_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is a Ctrl-C in disguise: noted in the current block, or a ``KeyboardInterrupt`` in its chain.

    pybind11 turns a ``KeyboardInterrupt`` raised while an extension module initialises (``import mujoco``
    runs ``mujoco._specs``' init) into ``ImportError: initialization failed`` whose cause is the interrupt;
    outside a :func:`ctrl_c_noted` block only the chain tells (a Ctrl-C noted in an earlier block is not
    this error's)."""
    if _SEEN["active"] and _SEEN["ctrl_c"]:
        return True
    seen: set[int] = set()
    link: BaseException | None = exc
    while link is not None and id(link) not in seen:
        if isinstance(link, KeyboardInterrupt):
            return True
        seen.add(id(link))
        link = link.__cause__ or link.__context__
    return False


def reraise_if_interrupted(exc: BaseException) -> None:
    """Raise ``KeyboardInterrupt`` (from ``exc``) if Ctrl-C arrived: ``exc`` is then its disguise."""
    if is_disguised_interrupt(exc):
        raise KeyboardInterrupt from exc
