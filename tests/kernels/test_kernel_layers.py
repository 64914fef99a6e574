"""The compiled engine's packages point one way: ``hoist_kernels`` at the bottom, the laws' and the plants' above it.

Read from the sources (every ``import`` and ``from ... import`` of each kernel
module, at any depth in the module), not from what happens to be imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {"hoist_kernels": ROOT / "hoist_kernels", "controllers.kernels": ROOT / "controllers" / "kernels",
            "hoist_mj.kernels": ROOT / "hoist_mj" / "kernels"}
OURS = ("hoist_kernels", "hoist_mj", "controllers")


def _imports(folder: Path) -> set[str]:
    out = set()
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.add(node.module)
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
    return {m for m in out if m.split(".")[0] in OURS}


def _package_of(module: str) -> str | None:
    for name in PACKAGES:
        if module == name or module.startswith(name + "."):
            return name
    return None


def test_the_bottom_layer_imports_nothing_of_the_project():
    assert {m.split(".")[0] for m in _imports(PACKAGES["hoist_kernels"])} <= {"hoist_kernels"}


def test_no_cycle_between_the_kernel_packages():
    edges = {name: {p for m in _imports(folder) if (p := _package_of(m)) not in (None, name)}
             for name, folder in PACKAGES.items()}
    assert edges == {"hoist_kernels": set(), "controllers.kernels": {"hoist_kernels", "hoist_mj.kernels"},
                     "hoist_mj.kernels": {"hoist_kernels"}}
    # hoist_mj.kernels takes nothing from the laws (the package cycle this replaced).
    assert not any(m.startswith("controllers") for m in _imports(PACKAGES["hoist_mj.kernels"]))


def _imported_names(module: str) -> set[str]:
    tree = ast.parse((ROOT / module).read_text())
    return {a.asname or a.name for node in ast.walk(tree) if isinstance(node, (ast.Import, ast.ImportFrom))
            for a in node.names}


def _private_reads(module: str) -> set[str]:
    """Attributes ``x._name`` read on anything but ``self`` (another object's private fields; a named tuple's
    public ``_replace`` and the like aside)."""
    tree = ast.parse((ROOT / module).read_text())
    return {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute) and node.attr.startswith("_")
            and not node.attr.startswith("__") and node.attr not in _NAMEDTUPLE
            and not (isinstance(node.value, ast.Name) and node.value.id == "self")}


_NAMEDTUPLE = {"_replace", "_asdict", "_fields", "_make"}


LAWS = {"FuzzySkyhook", "PIDSemiActive", "Skyhook", "Groundhook", "HybridSkyGround", "ClippedOptimal",
        "ActiveSkyhook", "ConstantCurrent", "NoDamper"}


def test_the_engine_names_no_plant_law_or_actuator():
    # It asks each part for its compiled form (plant.compiled(), controller.kernel(), ...).
    names = _imported_names("hoist_mj/sim/compiled.py")
    assert not names & (LAWS | {"Prototype", "AnalyticPlant", "MRDampers", "NoDampers", "IdealForce"})
    assert not _private_reads("hoist_mj/sim/compiled.py")


def test_the_batch_runs_name_no_law_and_read_no_private_field():
    # Any registered law by name, through its own kernel: no law class, no pid._pole.
    assert not _imported_names("hoist_mj/sim/batch_analytic.py") & LAWS
    assert not _private_reads("hoist_mj/sim/batch_analytic.py")
