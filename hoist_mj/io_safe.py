"""Output files written safely: checked before a run, written under a temporary name and renamed, strict JSON.

Every output of the command line goes through :func:`atomic_path` (or the
``write_*`` helpers built on it): the file is written to a hidden temporary
name beside the target (``.<stem>.tmp<pid><suffix>``, the same suffix so
writers that pick a format from it still do) and renamed over the target
only once complete (``os.replace``, atomic on one file system).  An
interruption (Ctrl-C, a full disk, an exception) removes the temporary, so a
file carrying its final name is always whole; a temporary left by a killed
process is removed the next time the same file is written.

The data is flushed to disk (``fsync``) before the rename, so after a crash
the final name holds the old file or the whole new one, never an empty one.
A table that grows as a long run goes (the sweep's ``results.csv``) is
appended to through :class:`AppendStream`, one ``write`` call per whole row.

JSON is strict (RFC 8259): NaN and infinities, which ``json.dumps`` would write
as the bare tokens ``NaN`` / ``Infinity`` that strict parsers reject, are
written as ``null``.  :func:`dumps` is the one JSON encoder of every output
(files and the ``--json`` of every command); ``tests/hostile/test_one_writer.py``
fails on any other writer in the package.
"""

from __future__ import annotations

import glob
import json
import math
import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from hoist_mj.errors import OutputError

_TMP_TAG = ".tmp"


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


# ----------------------------------------------------------- path checks
def check_out_dir(value: str | Path | None, flag: str = "--out", create: bool = True) -> Path:
    """The output folder ``value``, created and known writable, or an :class:`OutputError` naming ``flag``.

    Run before the work starts, so a bad path costs nothing.  Refused: an
    empty path (it would mean the current folder), an existing file, a path
    under a file, a folder that cannot be created or written.  With
    ``create=False`` only what can be told without creating anything is
    checked (empty, a file, a path under a file).
    """
    if value is None or not str(value).strip():
        raise OutputError(f"{flag} {str(value or '')!r} is empty: allowed a folder path (created if missing)")
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{flag} {path}: is a file; allowed a folder (created if missing)")
    if not create:
        existing = next((p for p in path.parents if p.exists()), None)
        if existing is not None and not existing.is_dir():
            raise OutputError(f"{flag} {path}: a part of the path is a file ({existing}); allowed a folder path")
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{flag} {path}: a part of the path is a file; allowed a folder path") from None
    except OSError as exc:
        raise OutputError(f"{flag} {path}: cannot create the folder: {_why(exc)}") from None
    try:
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-check"):
            pass
    except OSError as exc:
        raise OutputError(f"{flag} {path}: cannot write into the folder: {_why(exc)}") from None
    return path


def check_out_file(value: str | Path | None, flag: str = "--out", suffixes: tuple[str, ...] = ()) -> Path:
    """The output file ``value`` with a writable folder, or an :class:`OutputError` naming ``flag``.

    ``suffixes`` (lower case, with the dot), if given, are the allowed file
    name endings.  The folder is created; the file itself is not touched.
    """
    if value is None or not str(value).strip():
        raise OutputError(f"{flag} {str(value or '')!r} is empty: allowed a file path")
    path = Path(value)
    example = f"{path / ('out' + (suffixes[0] if suffixes else ''))}"
    if path.is_dir() or str(value).endswith(("/", os.sep)):
        raise OutputError(f"{flag} {path}: is a folder; allowed a file path such as {example}")
    if suffixes and path.suffix.lower() not in suffixes:
        raise OutputError(f"{flag} {path}: allowed a file name ending in {' or '.join(suffixes)}")
    check_out_dir(path.parent, flag=f"{flag} {path}: folder")
    return path


# ----------------------------------------------------------- atomic writes
def temporary_name(path: Path) -> Path:
    """The hidden temporary name this process writes ``path`` under."""
    return path.with_name(f".{path.stem}{_TMP_TAG}{os.getpid()}{path.suffix}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


_TEMPORARY = re.compile(r"^\.(?P<stem>.+)" + re.escape(_TMP_TAG) + r"(?P<pid>\d+)(?P<suffix>\.[^.]*)?$")


def temporaries_in(folder: str | Path) -> list[Path]:
    """Every temporary (:func:`temporary_name`) in ``folder``, whatever process wrote it (a caller
    holding the folder's lock knows no live writer owns them)."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_file() and _TEMPORARY.match(p.name))


def remove_dead_temporaries_in(folder: str | Path) -> list[Path]:
    """Remove the temporaries in ``folder`` whose writing process no longer runs (one listing of the
    folder, whatever the number of files); returns what was removed."""
    removed = []
    for p in temporaries_in(folder):
        pid = int(_TEMPORARY.match(p.name).group("pid"))
        if pid != os.getpid() and not _alive(pid):
            try:
                p.unlink()
                removed.append(p)
            except OSError:
                pass
    return removed


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove temporaries of ``path`` left by processes that no longer run; returns what was removed."""
    pattern = re.compile(re.escape(f".{path.stem}{_TMP_TAG}") + r"(\d+)" + re.escape(path.suffix) + "$")
    removed = []
    try:
        candidates = list(path.parent.glob(f".{glob.escape(path.stem)}{_TMP_TAG}*"))
    except OSError:
        return removed
    for p in candidates:
        m = pattern.match(p.name)
        if m and int(m.group(1)) != os.getpid() and not _alive(int(m.group(1))):
            try:
                p.unlink()
                removed.append(p)
            except OSError:
                pass
    return removed


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path to write; on success it is renamed to ``path``, on any exception removed.

    The folder is created.  An ``OSError`` while writing becomes an
    :class:`OutputError` naming ``path``.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; cannot write a file there")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{path}: cannot create its folder: {_why(exc)}") from None
    remove_stale_temporaries(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        _fsync(tmp)  # the data is on disk before the name points at it
        os.replace(tmp, path)
    except BaseException as exc:  # Ctrl-C included: never leave a partial file behind
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"{path}: cannot write: {_why(exc)}") from exc
        raise


def _fsync(tmp: Path) -> None:
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, obj: Any, indent: int | None = 2) -> Path:
    """Write ``obj`` as strict JSON (:func:`dumps`) to ``path`` atomically."""
    return write_text(path, dumps(obj, indent=indent) + "\n")


def save_figure(fig, path: str | Path, **savefig_kwargs) -> Path:
    """``fig.savefig`` to ``path`` atomically (the format follows the suffix)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **savefig_kwargs)
    return path


class AppendStream:
    """A file that grows by whole lines as a long run goes (an existing file, opened for appending).

    Each :meth:`append` is one ``os.write`` of whole lines on a descriptor
    opened with ``O_APPEND``: a signal or a killed process cannot split a
    line, and a short write (a full disk) is an :class:`OutputError` naming
    the file.  Start the file whole with :func:`write_bytes` first.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot open to append: {_why(exc)}") from None

    def append(self, data: bytes) -> None:
        try:
            n = os.write(self._fd, data)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write: {_why(exc)}") from None
        if n != len(data):
            raise OutputError(f"{self.path}: short write ({n} of {len(data)} bytes): is the disk full?")

    def close(self) -> None:
        os.close(self._fd)


# ----------------------------------------------------------- strict JSON
def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON types: numpy arrays and scalars unpacked, paths as text, NaN and inf as ``None``."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def dumps(obj: Any, **kwargs) -> str:
    """Strict JSON text of ``obj`` (``null`` for NaN and infinities; see :func:`jsonable`)."""
    return json.dumps(jsonable(obj), allow_nan=False, **kwargs)
