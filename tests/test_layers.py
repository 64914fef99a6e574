"""The import graph: layers point one way (issue "One compiled form", item 4).

Read from the source with ``ast`` (no imports run), every ``import`` and
``from ... import`` of the installed packages, at any depth (function-level
imports count: a cycle broken by a late import is still a cycle).  Rules:

* no cycle between modules, and none between the packages two levels deep
  (``hoist_mj.studies``, ``hoist_mj.views``, ``controllers.kernels``, ...);
* no study imports a view (studies return data, views draw it);
* no command module imports :mod:`hoist_mj.cli.main` (which imports them).
"""

from __future__ import annotations

import ast
import collections
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hoist_mj", "controllers", "hoist_kernels")


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = p
    return mods


def import_graph() -> dict[str, set[str]]:
    """Module -> the project's modules it imports (a ``from pkg import sub`` names ``sub`` only)."""
    mods = _modules()

    def known(name: str) -> str:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    edges: dict[str, set[str]] = collections.defaultdict(set)
    for m, path in mods.items():
        package = m if path.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                subs = [f"{base}.{a.name}" for a in node.names]
                targets = [s for s in subs if s in mods] or [base]
            else:
                continue
            for t in targets:
                k = known(t)
                if k and k != m:
                    edges[m].add(k)
    return edges


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


@pytest.fixture(scope="module")
def graph():
    return import_graph()


@pytest.mark.slow
def test_the_graph_is_read(graph):
    # A reader that found nothing would pass every rule below.
    assert "hoist_mj.cli.common" in graph["hoist_mj.cli.main"]
    assert "hoist_mj.model.params" in graph["hoist_mj.model.guide"]


def test_no_module_cycles(graph):
    assert cycles(graph) == []


def test_no_package_cycles(graph):
    def pkg(m):
        return ".".join(m.split(".")[:2])

    packages: dict[str, set[str]] = collections.defaultdict(set)
    for a, targets in graph.items():
        for b in targets:
            if pkg(a) != pkg(b):
                packages[pkg(a)].add(pkg(b))
    assert cycles(packages) == []


def test_no_study_imports_a_view(graph):
    bad = sorted((a, b) for a, t in graph.items() for b in t
                 if a.startswith("hoist_mj.studies") and b.startswith("hoist_mj.views"))
    assert bad == []


def test_commands_do_not_import_the_parser(graph):
    bad = sorted(a for a, t in graph.items() if a.startswith("hoist_mj.cli.") and a != "hoist_mj.cli.main"
                 and a not in ("hoist_mj.cli", "hoist_mj.cli.__main__") and "hoist_mj.cli.main" in t)
    assert bad == []


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
