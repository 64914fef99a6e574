"""Where sweep cases run: in this process, in a local process pool, or on Dask (a LocalCluster or a scheduler).

Every executor is a ``concurrent.futures.Executor`` running the same pure
function on the same inputs, so every executor gives the same numbers to the
last digit.

Local worker processes belong to the driver: they die with it (on Linux the
kernel kills them when it dies, ``PR_SET_PDEATHSIG``; elsewhere a thread in
each worker watches its parent), and they ignore Ctrl-C, which the terminal
sends to the whole process group: the driver alone handles it, stops the
workers and says so in one line.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from hoist_mj.errors import ParameterError


class SerialExecutor(cf.Executor):
    """Runs each call in this process when its result is asked for (``--workers 1``).

    Deferring to ``result()`` keeps the serial sweep streaming (one case run,
    recorded, the next one run) through the same loop as the pools.
    """

    def __init__(self):
        self._pending: list[tuple[cf.Future, Callable, tuple]] = []

    def submit(self, fn, /, *args, **kwargs):
        fut: cf.Future = cf.Future()
        self._pending.append((fut, fn, args))
        return fut

    def run_pending(self) -> Iterator[cf.Future]:
        while self._pending:
            fut, fn, args = self._pending.pop(0)
            if fut.cancelled():
                continue
            fut.set_running_or_notify_cancel()
            try:
                fut.set_result(fn(*args))
            except BaseException as exc:  # KeyboardInterrupt included: the caller decides
                fut.set_exception(exc)
                if not isinstance(exc, Exception):
                    raise
            yield fut

    def shutdown(self, wait=True, *, cancel_futures=False):
        if cancel_futures:
            for fut, _, _ in self._pending:
                fut.cancel()
            self._pending.clear()


@dataclass
class ExecutorSpec:
    """Which executor: ``workers`` local processes (1 = serial), or Dask."""

    workers: int | None = None
    dask_local: int | None = None
    dask_address: str | None = None
    connect_timeout: float = 20.0  # s to wait for a remote scheduler

    def __post_init__(self) -> None:
        chosen = [n for n, v in (("workers", self.workers), ("dask_local", self.dask_local),
                                 ("dask_address", self.dask_address)) if v is not None]
        if len(chosen) > 1:
            raise ParameterError(f"choose one executor: got {' and '.join(chosen)}")
        for name in ("workers", "dask_local"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ParameterError(f"{name} = {v!r} is invalid: allowed an integer >= 1 (number of processes)")

    def describe(self) -> str:
        if self.dask_address:
            return f"Dask scheduler {self.dask_address}"
        if self.dask_local:
            return f"Dask LocalCluster, {self.dask_local} worker(s)"
        n = self.workers or os.cpu_count() or 1
        return "serial, in process" if n == 1 else f"{n} local processes"


# --------------------------------------------------------------------------- worker processes
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: s between two looks at the parent where the kernel cannot be asked to kill the worker.
PARENT_POLL_S = 0.5


def die_with_parent(parent_pid: int) -> None:
    """End this process when ``parent_pid`` (its parent) ends, however it ends.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, then a check that the parent
    did not end before the call.  Elsewhere: a daemon thread that exits the
    process within ``PARENT_POLL_S`` of the parent's end (the worker is then
    re-parented, so its parent pid changes).
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0:
                if os.getppid() != parent_pid:
                    os._exit(1)
                return
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _pool_worker_init(parent_pid: int) -> None:
    # First thing in every pool worker: Ctrl-C is the driver's to handle, and the worker dies with the driver.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid)


def dask_setup(worker) -> None:
    """Dask preload hook, run in each LocalCluster worker process (restarted ones too): Ctrl-C is the driver's."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore Ctrl-C for the block, so processes started in it begin with Ctrl-C ignored (kept across exec)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _stop_workers(pool: cf.ProcessPoolExecutor) -> None:
    # The running cases' results are not wanted any more (the sweep is ending on an
    # exception or Ctrl-C): end their processes rather than wait for them to finish.
    for p in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            p.terminate()


def process_pool(n: int) -> cf.ProcessPoolExecutor:
    """A pool of ``n`` spawned worker processes that ignore Ctrl-C and die with this process.

    The workers are started here, with Ctrl-C ignored, so that none can catch
    the terminal's Ctrl-C before its initializer has run.  They die with the
    thread that started them (the kernel's rule), so create the pool in a
    thread that outlives it (normally the main thread).
    """
    # spawn, not fork: a forked child inherits the driver's threads and MuJoCo state.
    pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_pool_worker_init, initargs=(os.getpid(),))
    with _sigint_ignored():
        for _ in range(n):
            pool.submit(os.getpid)  # each submit starts one worker until there are n
    return pool


@contextlib.contextmanager
def executor(spec: ExecutorSpec) -> Iterator[cf.Executor]:
    """A ``concurrent.futures.Executor`` for ``spec``; shuts it (and a LocalCluster) down on exit.

    Leaving the block on an exception (Ctrl-C included) ends a process pool's
    workers at once instead of waiting for their running cases.
    """
    if spec.dask_address or spec.dask_local:
        with _dask_executor(spec) as ex:
            yield ex
        return
    n = spec.workers or os.cpu_count() or 1
    if n == 1:
        yield SerialExecutor()
        return
    ex = process_pool(n)
    try:
        yield ex
    except BaseException:
        _stop_workers(ex)
        raise
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _dask_executor(spec: ExecutorSpec) -> Iterator[cf.Executor]:
    try:
        import logging

        from distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError("the Dask executors need dask.distributed: pip install 'hoist-mj[distributed]'") from None
    if spec.dask_local:
        # One single-threaded process per worker: the simulation holds the GIL.  The
        # workers start with Ctrl-C ignored, and the preload keeps it so in restarted ones.
        # Logs below CRITICAL stay quiet: a case's own failure comes back as its record, a
        # lost worker as KilledWorker, and closing a cluster whose workers are busy (Ctrl-C)
        # otherwise prints their heartbeat errors.  No dashboard, and the scheduler's HTTP
        # routes on a free port: the default 8787 may be another cluster's on a shared machine.
        with _sigint_ignored():
            cluster = LocalCluster(n_workers=spec.dask_local, threads_per_worker=1, processes=True,
                                   dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                                   silence_logs=logging.CRITICAL, preload=[__name__])
            client = Client(cluster)
    else:
        cluster = None
        try:
            client = Client(spec.dask_address, timeout=f"{spec.connect_timeout}s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"--dask {spec.dask_address}: cannot reach the scheduler ({exc})") from None
    try:
        # pure=False: a case is re-run if asked again, never served from another sweep's cache.
        ex = client.get_executor(pure=False)
        ex.dask_client = client
        yield ex
    finally:
        with _sigint_ignored():  # a second Ctrl-C must not leave the cluster half closed
            client.close()
            if cluster is not None:
                cluster.close()


def _warm() -> int:
    # Import what a case needs (MuJoCo, SciPy, the controllers, the compiled
    # engine's kernels: numba and its cache) so no case pays for it.
    from controllers.kernels import fuzzy_skyhook, passive, pid, skyhook  # noqa: F401
    from hoist_kernels import chain  # noqa: F401
    from hoist_mj.kernels import actuation, analytic_loop, prototype_loop  # noqa: F401
    from hoist_mj.model import statespace  # noqa: F401
    from hoist_mj.sim import compiled, loop, prototype  # noqa: F401
    return os.getpid()


def warm_up(ex: cf.Executor, n: int) -> None:
    """Start the workers (process spawn, imports) before timing anything."""
    if isinstance(ex, SerialExecutor):
        return
    for f in [ex.submit(_warm) for _ in range(n)]:
        f.result()
