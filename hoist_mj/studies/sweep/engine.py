"""Running a sweep: each case through an executor, recorded as it finishes, resumable, reduced against ``none``.

:func:`run_sweep` first checks its output folder (:func:`.folder.claim`: it
never deletes finished results it was not asked to), then writes, as each
case finishes:

* ``cases/<key>.json`` -- the case's inputs, every metric of
  :func:`hoist_mj.studies.metrics.summarize` (per-shoe lists included), the plant's
  events and the warnings they raise, run time and status (``ok``,
  ``warning`` or ``failed``); written atomically, so it is the record that
  ``resume`` trusts;
* one appended row of ``results.csv`` -- one column per override key,
  ``controller``, the scalar metrics, ``status``, ``error``, ``warning``, run
  time and the case key.

When the sweep ends, ``results.csv`` is rewritten in case order with the
reductions against the ``none`` case of the same grid point filled in, so
the final table does not depend on the executor, on the order in which
cases finished or on how many times the sweep was interrupted.

``sweep.json`` says what the folder holds and always agrees with
``results.csv``: ``"status": "running"`` (written before the table is started:
the table then holds some of the ``cases``), ``"interrupted"`` (written after
the table's last row: ``done`` rows) or ``"complete"`` (written after the final
table: ``results_sha256`` is that table's hash).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import socket
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hoist_mj.deprecation import renamed_keywords
from hoist_mj.errors import OutputError
from hoist_mj.interrupts import ctrl_c_noted, reraise_if_interrupted
from hoist_mj.model.config_io import config_from_dict, with_overrides
from hoist_mj.progress import advance, progress_bar
from hoist_mj.studies.sweep import folder, store
from hoist_mj.studies.sweep.cases import Case, code_version
from hoist_mj.studies.sweep.events import run_warnings, warning_text
from hoist_mj.studies.sweep.executors import ExecutorSpec, SerialExecutor, executor

#: The controller every other one is reduced against, at the same grid point.
BASELINE = "none"


# --------------------------------------------------------------------------- one case
def run_case(case: Case) -> dict:
    """Run one case; never raises for a case's own failure (bad parameter, diverged run).

    Returns the record written to ``cases/<key>.json``: inputs, ``status``
    (``"ok"``; ``"warning"`` when the run's events include a contact loss, an
    end-stop hit or an energy runaway, listed in ``warnings``; ``"failed"``),
    ``error`` (message, empty unless failed), all metrics, plant events,
    ``wall_time_s`` and where it ran (``worker``).
    """
    t0 = time.perf_counter()
    rec: dict[str, Any] = {"key": case.key, "overrides": [list(kv) for kv in case.overrides],
                           "controller": case.controller, "plant": case.plant_kind, "base": case.base,
                           "worker": f"{socket.gethostname()}:{os.getpid()}", "code": case.code}
    try:
        if code_version() != case.code:
            raise RuntimeError(f"this worker runs hoist-mj code {code_version()}, the sweep was set up with "
                               f"{case.code}: install the same hoist-mj version on every worker")
        from hoist_mj.sim import loop
        from hoist_mj.studies.metrics import summarize

        cfg = with_overrides(config_from_dict(case.base), dict(case.overrides))
        res = loop.run(cfg, case.controller, plant_kind=case.plant_kind)
        metrics = summarize(res, cfg)
        events = res.meta.get("events")
        if isinstance(events, dict) and "contact_lost" in events:
            metrics["contact_lost"] = bool(events["contact_lost"])
        warnings = run_warnings(events)
        rec.update(status="warning" if warnings else "ok", error="", metrics=metrics, events=events,
                   warnings=warnings)
    except Exception as exc:  # a failing case is data, the sweep goes on
        reraise_if_interrupted(exc)  # ... but not a Ctrl-C that the call it landed in disguised (a TypeError)
        rec.update(status="failed", error=f"{type(exc).__name__}: {exc}", metrics={}, events=None, warnings=[])
    rec["wall_time_s"] = time.perf_counter() - t0
    return rec


def _infra_failure(case: Case, exc: BaseException) -> dict:
    return {"key": case.key, "overrides": [list(kv) for kv in case.overrides], "controller": case.controller,
            "plant": case.plant_kind, "base": case.base, "worker": "", "code": case.code, "status": "failed",
            "metrics": {},
            "events": None, "warnings": [], "error": f"executor: {type(exc).__name__}: {exc}",
            "wall_time_s": float("nan")}


# --------------------------------------------------------------------------- reductions
def baseline_reductions(cases: Sequence[Case], records: dict[str, dict]) -> dict[str, dict]:
    """Per case key, the Table-5 reductions against the ``none`` case of its grid point.

    A case with a warning has its numbers and gets its reductions (its row
    says ``warning``); a failed case, or one whose baseline failed, gets none.
    """
    from hoist_mj.studies.metrics import reductions

    base_of: dict[tuple, dict] = {}
    for c in cases:
        r = records.get(c.key)
        if c.controller == BASELINE and r and r["status"] != "failed":
            base_of[(c.plant_kind, c.point())] = r["metrics"]
    out = {}
    for c in cases:
        r = records.get(c.key)
        b = base_of.get((c.plant_kind, c.point()))
        if r and r["status"] != "failed" and b is not None:
            out[c.key] = reductions(r["metrics"], b)
    return out


# --------------------------------------------------------------------------- the sweep
@dataclass
class SweepResult:
    """What :func:`run_sweep` did: every record (case order), and what ran this time."""

    cases: list[Case]
    records: list[dict]
    executed: list[str]  # keys run in this call (not skipped by resume)
    skipped: list[str]
    reductions: dict[str, dict]
    out: Path
    wall_time_s: float
    executor: str

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r["status"] == "failed"]

    @property
    def warned(self) -> list[dict]:
        """Records of runs that finished with a warning (:mod:`hoist_mj.studies.sweep.events`)."""
        return [r for r in self.records if r["status"] == "warning"]


def _case_summary(rec: dict) -> dict:
    return {"key": rec["key"], "case": dict(rec["overrides"]), "controller": rec["controller"]}


@renamed_keywords(progress="show_progress")
def run_sweep(cases: Sequence[Case], out: str | Path, spec: ExecutorSpec | None = None, *,
              resume: bool = False, retry_failed: bool = False, force: bool = False, show_progress: bool = True,
              grid_keys: Sequence[str] | None = None, label: str = "sweep", max_pool_restarts: int = 2,
              on_executor: Callable[[cf.Executor], None] | None = None,
              pool: cf.Executor | None = None, manifest: dict | None = None) -> SweepResult:
    """Run ``cases``, recording each as it finishes in ``out``; return all records.

    Parameters
    ----------
    cases : the cases (see :func:`hoist_mj.studies.sweep.cases.make_cases`); their order is the table's order.
    out : output folder (``results.csv``, ``sweep.json``, ``cases/``).
    spec : executor choice (default: one local process per core).
    resume : skip cases already recorded in ``out/cases`` (ok, warning or failed).
    retry_failed : with ``resume``, run the failed ones again.
    force : delete the case records in ``out`` (with ``resume``: only those of
        other cases) instead of refusing to run over them.
    show_progress : draw the progress bar on stderr (when it is a terminal).
    grid_keys : override keys that get a CSV column (default: those of the first case).
    max_pool_restarts : a process pool whose worker died (``BrokenProcessPool``)
        is restarted this many times for the cases it lost; after that they
        are recorded as failed.
    on_executor : called with the executor once it is up (tests use it to kill a worker).
    pool : an executor that is already running (e.g. warmed up, or your own
        ``distributed.Client(...).get_executor()``); it is used as is and not
        shut down, ``spec`` then only labels the run.  A broken pool cannot be
        restarted: its lost cases are recorded as failed.
    manifest : what describes the sweep in ``sweep.json`` besides its counts
        (the CLI puts the grid, controllers, plant and base configuration there).

    Raises ``OutputError`` before any case runs if ``out`` is a file, is in use
    by another sweep, or holds finished results that neither ``resume`` nor
    ``force`` allows to reuse or delete (:func:`hoist_mj.studies.sweep.folder.claim`).
    ``KeyboardInterrupt`` cancels the cases not started, keeps every finished
    one, marks ``sweep.json`` interrupted and propagates.
    """
    spec = spec or ExecutorSpec()
    out = Path(out)
    cases = list(cases)
    if grid_keys is None:
        grid_keys = [k for k, _ in cases[0].overrides] if cases else []
    grid_keys = list(grid_keys)
    header = store.columns(grid_keys)
    folder.check_is_folder(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {out}: {exc.strerror or exc}") from None
    with folder.locked(out):
        records = folder.claim(out, {c.key for c in cases}, resume=resume, force=force)
        if retry_failed:
            records = {k: r for k, r in records.items() if r["status"] != "failed"}
        return _run(cases, out, spec, records, header, grid_keys, show_progress=show_progress, label=label,
                    max_pool_restarts=max_pool_restarts, on_executor=on_executor, pool=pool,
                    manifest=dict(manifest or {}))


def _run_pending(pending, spec, pool, on_executor, record, max_pool_restarts) -> None:
    """Run the ``pending`` cases, ``record`` each result; restart a broken process pool for its lost cases."""
    restarts = 0
    while pending:
        lost: list[Case] = []
        with (contextlib.nullcontext(pool) if pool is not None else executor(spec)) as ex:
            if on_executor is not None:
                on_executor(ex)
            futs = {ex.submit(run_case, c): c for c in pending}
            try:
                done_iter = ex.run_pending() if isinstance(ex, SerialExecutor) else cf.as_completed(futs)
                for fut in done_iter:
                    case = futs[fut]
                    try:
                        rec = fut.result()
                    except cf.process.BrokenProcessPool:
                        lost.append(case)
                        continue
                    except cf.CancelledError:
                        continue
                    except Exception as exc:  # e.g. dask KilledWorker after its own retries
                        rec = _infra_failure(case, exc)
                    record(rec)
            except BaseException:
                for f in futs:
                    f.cancel()
                raise
        pending = []
        if lost:
            restarts += 1
            if restarts > max_pool_restarts or pool is not None:
                for case in lost:
                    record(_infra_failure(case, RuntimeError(
                        f"worker process died {restarts} times with this case in flight")))
            else:
                pending = lost


def _run(cases: list[Case], out: Path, spec: ExecutorSpec, records: dict[str, dict], header: list[str],
         grid_keys: list[str], *, show_progress: bool, label: str, max_pool_restarts: int,
         on_executor: Callable[[cf.Executor], None] | None, pool: cf.Executor | None,
         manifest: dict) -> SweepResult:
    skipped = [c.key for c in cases if c.key in records]
    pending = [c for c in cases if c.key not in records]
    csv_path, json_path = out / store.RESULTS, out / store.MANIFEST
    manifest.update(executor=spec.describe(), cases=len(cases), results=str(csv_path))
    # sweep.json first, then the table: "running" claims no row count, so the two agree at every instant.
    store.write_json(json_path, {**manifest, "status": "running"})
    # Start the streaming table from the records on disk: a row whose record never landed disappears here.
    store.write_csv(csv_path, header, (store.csv_row(records[c.key], grid_keys) for c in cases if c.key in records))
    bar = progress_bar(f"{label} ({spec.describe()})", len(cases), len(skipped), enabled=show_progress)
    executed: list[str] = []
    t0 = time.perf_counter()
    table = store.RowAppender(csv_path)

    def record(rec: dict) -> None:
        rec = store.record_as_stored(rec)  # the same record whether just run or read back on resume
        store.write_json(out / store.CASES / f"{rec['key']}.json", rec)  # the record first: resume trusts it
        table.append(store.csv_row(rec, grid_keys))
        records[rec["key"]] = rec
        executed.append(rec["key"])
        advance(bar, failed=rec["status"] == "failed")

    try:
        with ctrl_c_noted():
            _run_pending(pending, spec, pool, on_executor, record, max_pool_restarts)
    except BaseException:
        # After the table's last row: "interrupted" with exactly the rows it holds (counted on
        # disk: the interruption may have landed between a row's write and its count).
        with contextlib.suppress(Exception):
            store.write_json(json_path, {**manifest, "status": "interrupted",
                                                "done": len(store.result_keys(out))})
        raise
    finally:
        table.close()
        bar.close()
    wall = time.perf_counter() - t0
    red = baseline_reductions(cases, records)
    sha = store.write_csv(csv_path, header, (store.csv_row(records[c.key], grid_keys, red.get(c.key)) for c in cases))
    result = SweepResult(cases, [records[c.key] for c in cases], executed, skipped, red, out, wall, spec.describe())
    manifest.update(status="complete", done=len(cases), ran=len(executed), skipped=len(skipped),
                    failed=[{**_case_summary(r), "error": r["error"]} for r in result.failed],
                    warnings=[{**_case_summary(r), "warning": warning_text(r.get("warnings") or [])}
                              for r in result.warned],
                    wall_time_s=wall, cases_per_s=len(executed) / wall if wall > 0 else float("nan"),
                    results_sha256=sha)
    # After the final table: a "complete" sweep.json always describes the table on disk.
    store.write_json(json_path, manifest)
    return result
