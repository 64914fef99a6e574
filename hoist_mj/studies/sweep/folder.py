"""The output folder before a sweep runs: one driver at a time, finished results never deleted unless asked.

:func:`claim` is called before any case runs.  It takes the folder's lock
(a second driver on the same folder is refused while the first one lives; the
lock goes with its process, however it ends), then looks at what the folder
holds:

* nothing of a sweep (or no finished case): the sweep starts;
* finished case records or result rows, without ``resume`` or ``force``:
  refused, saying what is there and what ``--resume`` or ``--force`` would do;
* with ``resume``: the records of this sweep's cases are kept (the sweep may
  have grown since); records of other cases (another grid, configuration,
  plant or code) are refused, because this sweep's ``results.csv`` and
  ``sweep.json`` would replace theirs;
* with ``force``: records are deleted -- all of them, or with ``resume`` only
  those of other cases.

Stale temporaries (from a killed writer) are deleted in every case: holding
the lock, no live writer can own them.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from pathlib import Path

from hoist_mj.errors import OutputError
from hoist_mj.studies.sweep import store
from hoist_mj.studies.sweep.cases import code_version

LOCK = ".lock"


@contextlib.contextmanager
def locked(out: Path, what: str = "sweep") -> Iterator[None]:
    """Hold ``out``'s lock for the block; refuse (``OutputError``) if another live process holds it.

    ``what`` names the kind of run in the refusal (``"sweep"``, ``"dataset"``).

    An advisory ``flock`` on ``out/.lock``: the system releases it when the
    holder's process ends, even by SIGKILL, so a crash never leaves the folder
    locked.  Where ``fcntl`` does not exist (Windows) the folder is not locked.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    path = Path(out) / LOCK
    fh = open(path, "a+", encoding="utf-8")  # held open (and locked) for the whole block
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            raise OutputError(f"{out} is in use by another {what} ({holder}): wait for it to end, "
                              "or choose another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
        fh.flush()
        yield
    finally:
        fh.close()


def check_is_folder(out: Path) -> None:
    """Refuse (``OutputError``) an output path that is a file, or whose ``cases`` is one."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"output folder {out} is a file: allowed a folder (new, or one holding this sweep)")
    cases = out / store.CASES
    if cases.exists() and not cases.is_dir():
        raise OutputError(f"{cases} is a file: allowed a folder of case records")


def _other_cases(foreign: dict[str, dict], n_rows: int) -> str:
    """Why records are not this sweep's, as far as they tell."""
    codes = sorted({r.get("code") for r in foreign.values()} - {None, code_version()})
    why = "another grid, --config, plant or controllers, or an input file (a profile CSV) edited since"
    if codes and all(r.get("code") != code_version() for r in foreign.values()):
        why = f"made by hoist-mj code {', '.join(codes)}; this is {code_version()}"
    what = f"{len(foreign)} finished case record(s)" if foreign else f"{n_rows} result row(s)"
    return f"{what} of other cases ({why})"


def _describe_own(n_own: int, n_wanted: int, manifest: dict | None) -> str:
    if n_own >= n_wanted:
        return f"this sweep, finished ({n_own} of {n_wanted} cases)"
    if (manifest or {}).get("status") == "complete":
        return f"{n_own} of this sweep's {n_wanted} cases, from a finished smaller sweep"
    return f"this sweep, interrupted ({n_own} of {n_wanted} cases done)"


def claim(out: Path, wanted: set[str], *, resume: bool, force: bool) -> dict[str, dict]:
    """Check and tidy ``out`` for a sweep of the case keys ``wanted``; return the records it keeps.

    Call it holding :func:`locked`.  Raises ``OutputError`` (nothing touched)
    when the folder holds finished results the call was not asked to keep
    (``resume``) or delete (``force``).
    """
    out = Path(out)
    check_is_folder(out)
    (out / store.CASES).mkdir(parents=True, exist_ok=True)
    records = store.load_records(out)
    rows = store.result_keys(out)
    own = {k: r for k, r in records.items() if k in wanted}
    foreign = {k: r for k, r in records.items() if k not in wanted}
    foreign_rows = [k for k in rows if k not in wanted and k not in foreign]
    manifest = store.read_manifest(out)
    if not force:
        if resume and (foreign or foreign_rows):
            raise OutputError(
                f"{out} holds a different sweep: {_other_cases(foreign, len(foreign_rows))}. --resume continues "
                "only the same sweep (or a larger one); choose another --out, or add --force to delete those "
                "records and keep this sweep's")
        if not resume and (records or rows):
            if foreign or foreign_rows:
                what = f"a different sweep: {_other_cases(foreign, len(foreign_rows))}"
                if own:
                    what += f", and {len(own)} record(s) of this sweep's cases"
                offer = ("choose another --out, or rerun with --force to delete them and run this sweep "
                         "(--resume --force keeps the records of this sweep's cases)")
            elif not own:
                what = f"a results.csv of {len(rows)} row(s) whose case records are gone"
                offer = "choose another --out, or rerun with --force to replace it"
            else:
                what = _describe_own(len(own), len(wanted), manifest)
                done = len(own) >= len(wanted)
                offer = (f"rerun with --resume to {'reuse its results (nothing is rerun)' if done else 'finish it'}"
                         ", or with --force to delete its records and run it again")
            raise OutputError(f"{out} holds {what}: {offer}")
    for p in store.stale_temporaries(out):
        p.unlink(missing_ok=True)
    if force:
        if resume:
            doomed = [out / store.CASES / f"{key}.json" for key in foreign]
        else:
            doomed = list((out / store.CASES).glob("*.json"))  # unreadable ones too: a fresh start
        for p in doomed:
            p.unlink(missing_ok=True)
    return own if resume else {}
