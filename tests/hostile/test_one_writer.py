"""Guard 3, one writer: every output file of the package goes through hoist_mj/io_safe.py.

The scan reads the source of ``hoist_mj`` and ``controllers`` (AST, not text)
and refuses any way of writing a file or encoding JSON outside ``io_safe``:
``open(..., "w"/"a"/"x"/"+")``, ``os.open`` with write flags, ``Path.write_text``
/ ``write_bytes``, ``savefig``, ``np.save*`` / ``savetxt`` / ``tofile``,
``json.dump`` / ``json.dumps``.  A write is allowed only into the temporary that
``io_safe.atomic_path`` yields (``with atomic_path(p) as tmp: np.savez(tmp, ...)``),
or where ``ALLOWED`` says why the file is not an output.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
WRITER = "hoist_mj/io_safe.py"

#: Why a write is not an output file -> the (file, call) pairs it covers (one of each group must exist: the
#: kernel cache moves with the compiled engine's package).
ALLOWED = {
    "the sweep folder's lock file (flock), never read as a result": [("hoist_mj/studies/sweep/folder.py", "open")],
    "numba's kernel-cache stamp (hash of the kernel sources), a cache file, not an output": [
        ("hoist_mj/kernels/cache.py", "write_text"), ("hoist_kernels/cache.py", "write_text")],
    "canonical text hashed into a cache key, never written": [("hoist_mj/studies/cache_key.py", "json.dumps")],
    "a policy file's bytes built in memory, then written by io_safe.write_bytes": [("controllers/policy.py", "savez")],
}
_ALLOWED_PAIRS = {pair for pairs in ALLOWED.values() for pair in pairs}


def packages() -> list[str]:
    """The project's packages: the top-level folders pyproject's ``[tool.setuptools.packages.find]`` includes."""
    import tomllib

    include = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    return sorted({p.name for pattern in include["include"] for p in ROOT.glob(pattern.rstrip("*") + "*")
                   if (p / "__init__.py").is_file()})


_WRITE_ATTRS = {"write_text", "write_bytes", "savefig", "savez", "savez_compressed", "savetxt", "tofile"}
_WRITE_FLAGS = {"O_WRONLY", "O_RDWR", "O_APPEND", "O_CREAT", "O_TRUNC"}


def _call_name(call: ast.Call) -> str | None:
    f = call.func
    if isinstance(f, ast.Name) and f.id == "open":
        return "open"
    if not isinstance(f, ast.Attribute):
        return None
    owner = f.value.id if isinstance(f.value, ast.Name) else None
    if owner == "io_safe":
        return None  # the writer itself
    if f.attr in ("dump", "dumps") and owner == "json":
        return f"json.{f.attr}"
    if f.attr == "save" and owner in ("np", "numpy"):
        return "np.save"
    if f.attr == "open":
        return "os.open" if owner == "os" else "open"
    if f.attr in _WRITE_ATTRS:
        return f.attr
    return None


def _writes(call: ast.Call, name: str) -> bool:
    """Whether an ``open`` call opens for writing (other calls always write)."""
    if name == "open":
        mode = call.args[1] if len(call.args) > 1 else next((k.value for k in call.keywords if k.arg == "mode"),
                                                             None)
        if isinstance(call.func, ast.Attribute) and call.args and not isinstance(call.func.value, ast.Name):
            mode = call.args[0]  # Path(...).open(mode)
        return isinstance(mode, ast.Constant) and any(c in str(mode.value) for c in "wax+")
    if name == "os.open":
        return any(isinstance(n, ast.Attribute) and n.attr in _WRITE_FLAGS for n in ast.walk(call))
    return True


def _target(call: ast.Call) -> ast.AST | None:
    """The file a write goes to: the receiver of ``tmp.write_text(...)``, else the first argument."""
    if isinstance(call.func, ast.Attribute) and call.func.attr in ("write_text", "write_bytes", "tofile"):
        return call.func.value
    return call.args[0] if call.args else None


def raw_writes(source: str, rel: str) -> list[str]:
    """``file:line: call`` of every write in ``source`` that does not go through io_safe."""
    tree = ast.parse(source)
    temporaries: dict[ast.AST, set[str]] = {}  # node -> temporaries of the atomic_path blocks around it

    def visit(node: ast.AST, tmps: set[str]) -> None:
        if isinstance(node, ast.With):
            mine = set(tmps)
            for item in node.items:
                expr = item.context_expr
                func = expr.func if isinstance(expr, ast.Call) else None
                fname = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
                if fname == "atomic_path" and isinstance(item.optional_vars, ast.Name):
                    mine.add(item.optional_vars.id)
            tmps = mine
        temporaries[node] = tmps
        for child in ast.iter_child_nodes(node):
            visit(child, tmps)

    visit(tree, set())
    found = []
    for node, tmps in temporaries.items():
        if not isinstance(node, ast.Call):
            continue
        name = _call_name(node)
        if name is None or not _writes(node, name):
            continue
        target = _target(node)
        if name not in ("json.dump", "json.dumps") and isinstance(target, ast.Name) and target.id in tmps:
            continue  # into the temporary io_safe renames when complete
        if (rel, name) in _ALLOWED_PAIRS:
            continue
        found.append(f"{rel}:{node.lineno}: {name}")
    return found


@pytest.mark.slow
def test_no_output_is_written_outside_io_safe():
    found = []
    assert {"hoist_mj", "controllers"} <= set(packages())
    for pkg in packages():
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel != WRITER:
                found += raw_writes(path.read_text(encoding="utf-8"), rel)
    assert not found, ("writes outside hoist_mj/io_safe.py (use io_safe.write_text / write_json / write_bytes / "
                       "atomic_path / AppendStream, and io_safe.dumps for JSON):\n" + "\n".join(found))


@pytest.mark.parametrize("snippet, caught", [
    ('open(p, "w").write(s)', True),
    ('open(p, mode="a")', True),
    ('open(p)', False),
    ('Path(p).open("wb")', True),
    ('os.open(p, os.O_WRONLY | os.O_APPEND)', True),
    ('p.write_text("x")', True),
    ('fig.savefig(p)', True),
    ('io_safe.write_bytes(p, b"x")', False),
    ('np.savez(p, a=1)', True),
    ('json.dumps({"a": float("nan")})', True),
    ('with atomic_path(p) as tmp:\n    np.savez(tmp, a=1)\n    tmp.write_text("x")', False),
    ('with atomic_path(p) as tmp:\n    np.savez(p, a=1)', True),
])
def test_the_scan_catches_each_kind_of_raw_write(snippet, caught):
    # The guard itself can fail: each raw form is caught, the io_safe forms are not.
    assert bool(raw_writes(snippet, "hoist_mj/x.py")) is caught


def test_every_allowed_exception_still_exists():
    # A stale exception would silently allow the next raw write in that file.
    for why, pairs in ALLOWED.items():
        present = []
        for rel, name in pairs:
            path = ROOT / rel
            if path.is_file():
                tree = ast.parse(path.read_text(encoding="utf-8"))
                present += [rel for n in ast.walk(tree) if isinstance(n, ast.Call) and _call_name(n) == name]
        assert present, f"no file of {pairs} makes that call any more: drop its ALLOWED entry ({why})"


def test_outputs_are_strict_json_and_atomic(tmp_path, monkeypatch):
    import json

    from hoist_mj import io_safe
    from hoist_mj.errors import OutputError
    from hoist_mj.studies.sweep import store

    # Strict: NaN and infinities are null, in io_safe and in the sweep's records alike.
    store.write_json(tmp_path / "r.json", {"a": math.nan, "b": [math.inf, 1.0]})
    assert json.loads((tmp_path / "r.json").read_text(), parse_constant=pytest.fail) == {"a": None,
                                                                                         "b": [None, 1.0]}
    # Atomic: a full disk at the flush leaves the earlier good file whole and no temporary.
    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io_safe.os, "fsync", disk_full)
    with pytest.raises(OutputError, match=r"r\.json: cannot write: No space left on device"):
        store.write_json(tmp_path / "r.json", {"a": 2})
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": None, "b": [None, 1.0]}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]


def test_a_dead_writers_temporaries_are_removed_a_live_ones_kept(tmp_path):
    import os
    import subprocess
    import sys

    from hoist_mj import io_safe

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True).stdout.strip()
    stale, live = tmp_path / f".k1.tmp{dead}.json", tmp_path / f".k2.tmp{os.getppid()}.json"
    record = tmp_path / "k3.json"
    for p in (stale, live, record):
        p.write_text("{}")
    assert io_safe.remove_dead_temporaries_in(tmp_path) == [stale]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, record.name])
