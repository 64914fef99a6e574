"""One name per meaning (issue 20, item 4), and the old keywords kept for one release.

``plant`` is a plant object, ``plant_kind`` a registry name (``hoist_mj.sim.plants.PLANTS``);
``progress`` is a callback, ``show_progress`` the switch of a progress bar.  The source is read with
``ast`` (nothing imported): a parameter or dataclass field ``plant`` typed or defaulted as a string, or
``progress`` as a bool, is the old meaning back; so is a call passing ``plant="..."`` or
``progress=True/False/not x``.
"""

from __future__ import annotations

import ast
import inspect
import warnings
from pathlib import Path

import pytest

from hoist_mj.deprecation import renamed_keywords

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("hoist_mj", "controllers", "hoist_kernels", "scripts", "tests")
#: The benchmark's internals still say ``plant`` for the registry name: they are left to the multi-seed
#: benchmark work that edits the same lines (its public ``run_benchmark`` has ``plant_kind``).
LEFT_ALONE = {("hoist_mj/studies/benchmark.py", "Evaluation.plant"), ("hoist_mj/studies/benchmark.py", "train_score"),
              ("hoist_mj/studies/benchmark.py", "tune"), ("hoist_mj/studies/benchmark.py", "_baselines")}


def _is_str(node) -> bool:
    return (isinstance(node, ast.Name) and node.id == "str") or (
        isinstance(node, ast.Constant) and isinstance(node.value, str))


def _is_bool(node) -> bool:
    return (isinstance(node, ast.Name) and node.id == "bool") or (
        isinstance(node, ast.Constant) and isinstance(node.value, bool)) or (
        isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not))


def old_meanings(path: Path) -> list[tuple[str, int, str]]:
    """``(where, line, what)`` of every ``plant`` used as a name and ``progress`` as a switch in ``path``."""
    found = []
    tree = ast.parse(path.read_text(encoding="utf-8"))

    def bad(name, annotation, default) -> bool:
        checks = {"plant": _is_str, "progress": _is_bool}
        return name in checks and any(n is not None and checks[name](n) for n in (annotation, default))

    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            a = node.args
            pos = a.posonlyargs + a.args
            defaults = [None] * (len(pos) - len(a.defaults)) + list(a.defaults)
            for arg, d in [*zip(pos, defaults), *zip(a.kwonlyargs, a.kw_defaults)]:
                if bad(arg.arg, arg.annotation, d):
                    found.append((node.name, arg.lineno, f"parameter {arg.arg}"))
        elif isinstance(node, ast.ClassDef):
            for st in node.body:
                if isinstance(st, ast.AnnAssign) and isinstance(st.target, ast.Name) \
                        and bad(st.target.id, st.annotation, st.value):
                    found.append((f"{node.name}.{st.target.id}", st.lineno, "field"))
        elif isinstance(node, ast.Call) and getattr(node.func, "id", None) != "renamed_keywords":
            for kw in node.keywords:
                if bad(kw.arg, None, kw.value):
                    found.append(("call", kw.value.lineno, f"keyword {kw.arg}="))
    return found


@pytest.mark.slow
def test_plant_is_an_object_and_progress_a_callback_everywhere():
    this = Path(__file__).resolve()
    bad = [(str(p.relative_to(ROOT)), *hit) for top in SOURCES for p in sorted((ROOT / top).rglob("*.py"))
           if p.resolve() != this and ".venv" not in p.parts for hit in old_meanings(p)]
    bad = [b for b in bad if (b[0], b[1]) not in LEFT_ALONE]
    assert bad == [], "use plant_kind= for a registry name and show_progress= for a switch"


def test_the_checker_finds_the_old_meanings(tmp_path):
    # A checker that finds nothing would pass the test above.
    f = tmp_path / "old.py"
    f.write_text('def a(plant: str): ...\ndef b(x, plant="prototype"): ...\ndef c(*, progress: bool = True): ...\n'
                 'class C:\n    plant: str = "prototype"\n'
                 'run(plant="analytic")\nrun(progress=False)\nrun(progress=not quiet)\n'
                 'def ok(plant=None, progress=None): ...\nrun(plant=p, progress=bar)\n'
                 '@renamed_keywords(plant="plant_kind")\ndef d(plant_kind="prototype"): ...\n')
    assert [(w, what) for w, _, what in old_meanings(f)] == [
        ("a", "parameter plant"), ("b", "parameter plant"), ("c", "parameter progress"), ("C.plant", "field"),
        ("call", "keyword plant="), ("call", "keyword progress="), ("call", "keyword progress=")]


# --------------------------------------------------------------------------- the deprecated aliases
def test_renamed_keywords_maps_warns_and_refuses_both():
    @renamed_keywords(plant="plant_kind")
    def f(*, plant_kind: str = "prototype"):
        return plant_kind

    assert list(inspect.signature(f).parameters) == ["plant_kind"]
    with pytest.warns(DeprecationWarning, match=r"f\(\): the keyword plant= is deprecated, use plant_kind="):
        assert f(plant="analytic") == "analytic"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert f(plant_kind="analytic") == "analytic"  # the new name is silent
    with pytest.raises(TypeError, match="both plant= .* and plant_kind="):
        f(plant="analytic", plant_kind="analytic")


class _Reached(Exception):
    """Raised by a stand-in once the call got past the alias, carrying what it was given."""


def _public_signatures():
    from hoist_mj.envs.semi_active import SemiActiveEnv
    from hoist_mj.studies import sensitivity, sweep
    from hoist_mj.studies.benchmark import run_benchmark
    from hoist_mj.studies.dataset.engine import build_dataset

    return {"sweep.make_cases": (sweep.make_cases, "plant_kind"), "sweep.run_sweep": (sweep.run_sweep, "show_progress"),
            "sensitivity.make_cases": (sensitivity.make_cases, "plant_kind"),
            "run_sensitivity": (sensitivity.run_sensitivity, "plant_kind"),
            "run_sensitivity ": (sensitivity.run_sensitivity, "show_progress"),
            "run_benchmark": (run_benchmark, "plant_kind"), "build_dataset": (build_dataset, "show_progress"),
            "SemiActiveEnv": (SemiActiveEnv, "plant_kind")}


@pytest.mark.parametrize("name", sorted(_public_signatures()))
def test_public_signatures_carry_the_new_names(name):
    fn, new = _public_signatures()[name]
    params = inspect.signature(fn).parameters
    old = {"plant_kind": "plant", "show_progress": "progress"}[new]
    assert new in params and old not in params


def test_make_cases_plant_is_plant_kind():
    from hoist_mj.model.config_io import default_config
    from hoist_mj.studies import sweep

    cfg = default_config()
    with pytest.warns(DeprecationWarning, match="use plant_kind="):
        old = sweep.make_cases(cfg, {"scenario.speed": [9.0]}, ["none"], plant="analytic")
    new = sweep.make_cases(cfg, {"scenario.speed": [9.0]}, ["none"], plant_kind="analytic")
    assert [c.key for c in old] == [c.key for c in new] and new[0].plant_kind == "analytic"
    with pytest.warns(DeprecationWarning, match="use Case.plant_kind"):
        assert new[0].plant == "analytic"


def test_sensitivity_make_cases_plant_is_plant_kind():
    from hoist_mj.model.config_io import default_config
    from hoist_mj.studies import sensitivity

    cfg = default_config()
    with pytest.warns(DeprecationWarning, match="use plant_kind="):
        old, _ = sensitivity.make_cases(cfg, ["k_s"], (0.9, 1.0, 1.1), plant="analytic")
    new, _ = sensitivity.make_cases(cfg, ["k_s"], (0.9, 1.0, 1.1), plant_kind="analytic")
    assert [c.key for c in old] == [c.key for c in new] and {c.plant_kind for c in new} == {"analytic"}


def test_run_sweep_progress_is_show_progress(tmp_path, monkeypatch):
    from hoist_mj.studies import sweep
    from hoist_mj.studies.sweep import engine

    def stand_in(*args, show_progress, **kwargs):
        raise _Reached(show_progress)

    monkeypatch.setattr(engine, "_run", stand_in)
    cases = sweep.make_cases(_short(), {"scenario.speed": [9.0]}, ["none"], plant_kind="analytic")
    with pytest.warns(DeprecationWarning, match=r"run_sweep\(\): the keyword progress= is deprecated, "
                                                r"use show_progress="), pytest.raises(_Reached) as got:
        sweep.run_sweep(cases, tmp_path / "s", sweep.ExecutorSpec(workers=1), progress=False)
    assert got.value.args == (False,)


def test_run_sensitivity_plant_and_progress_are_plant_kind_and_show_progress(tmp_path, monkeypatch):
    from hoist_mj.studies import sensitivity, sweep

    def stand_in(cases, out, spec, *, show_progress, **kwargs):
        raise _Reached({c.plant_kind for c in cases}, show_progress)

    monkeypatch.setattr(sweep, "run_sweep", stand_in)
    with pytest.warns(DeprecationWarning) as said, pytest.raises(_Reached) as got:
        sensitivity.run_sensitivity(_short(), tmp_path, parameters=["k_s"], factors=(0.9, 1.0, 1.1),
                                    plant="analytic", progress=False)
    assert got.value.args == ({"analytic"}, False)
    assert sorted(str(w.message).rpartition(", ")[2] for w in said) == ["use plant_kind=", "use show_progress="]


def test_run_benchmark_plant_is_plant_kind(tmp_path, monkeypatch):
    from hoist_mj.studies import benchmark

    def stand_in(runner, scenarios, plant_kind):
        raise _Reached(plant_kind)

    monkeypatch.setattr(benchmark, "_baselines", stand_in)
    scen = benchmark.ScenarioSet({"a": {}}, {"b": {}}, "test")
    with pytest.warns(DeprecationWarning, match=r"run_benchmark\(\): the keyword plant= is deprecated, "
                                                r"use plant_kind="), pytest.raises(_Reached) as got:
        benchmark.run_benchmark(["none"], scen, 1, tmp_path, plant="analytic")
    assert got.value.args == ("analytic",)


def test_build_dataset_progress_is_show_progress(tmp_path, monkeypatch):
    from dataset_testing import write_spec

    from hoist_mj.studies.dataset import engine
    from hoist_mj.studies.dataset.spec import load_spec

    def stand_in(*args, show_progress, **kwargs):
        raise _Reached(show_progress)

    monkeypatch.setattr(engine, "_run_shards", stand_in)
    spec = load_spec(write_spec(tmp_path))
    with pytest.warns(DeprecationWarning, match=r"build_dataset\(\): the keyword progress= is deprecated, "
                                                r"use show_progress="), pytest.raises(_Reached) as got:
        engine.build_dataset(spec, tmp_path / "d", progress=False)
    assert got.value.args == (False,)


def test_semi_active_env_plant_is_plant_kind():
    import gymnasium

    import hoist_mj.envs  # noqa: F401  (registers the env)
    from hoist_mj.envs.semi_active import SemiActiveEnv

    with pytest.warns(DeprecationWarning, match=r"SemiActiveEnv.__init__\(\): the keyword plant= is deprecated, "
                                                r"use plant_kind="):
        env = SemiActiveEnv(plant="analytic")
    assert env.plant_kind == "analytic"
    env.close()
    with pytest.warns(DeprecationWarning, match="use plant_kind="):
        env = gymnasium.make("hoist_mj/SemiActive-v0", plant="analytic")  # the README's way in
    assert env.unwrapped.plant_kind == "analytic"
    env.close()


def _short():
    from hoist_mj.model.config_io import default_config, with_overrides

    return with_overrides(default_config(), {"scenario.duration": 0.2})
