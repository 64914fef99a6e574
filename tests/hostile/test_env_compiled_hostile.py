"""Hostile actions, steps and seeds against the environment's compiled step: it does what the Python path does.

The contract (``hoist_mj.envs.semi_active``): an action is converted as the loop converts a controller's
commands (``numpy.asarray(action, dtype=float)``), and one that is NaN, infinite, out of [0, 1] A, of another
shape or not numbers is refused with the loop's one ``ControllerError`` naming the tick, never clipped; the
refused step changes nothing.  Each case here runs on both engines and must give the same outcome, word for word.
"""

from __future__ import annotations

import numpy as np
import pytest

from hoist_mj.envs import SemiActiveEnv
from hoist_mj.errors import ControllerError, ParameterError

SCEN = """
[train.step]
scenario = { duration = 2.5 }
[heldout.other]
scenario = { duration = 2.5, speed = 7.0 }
"""
ENGINES = ("auto", "python")


@pytest.fixture(scope="module")
def scen(tmp_path_factory):
    f = tmp_path_factory.mktemp("hostile_env_compiled") / "scen.toml"
    f.write_text(SCEN, encoding="utf-8")
    return f


@pytest.fixture(scope="module", params=["prototype", "analytic"])
def envs(scen, request):
    pair = {engine: SemiActiveEnv(scenarios=scen, plant_kind=request.param, engine=engine) for engine in ENGINES}
    yield {**pair, "plant": request.param}
    for e in pair.values():
        e.close()


def assert_same(envs, a, b) -> None:
    """The engines' numbers: on the prototype to the bit, on the analytic model within round-off (1e-9,
    tests/envs/test_env_compiled.py)."""
    if envs["plant"] == "prototype":
        np.testing.assert_array_equal(a, b)
    else:
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def outcome(env, action):
    """``("ok", obs, reward)`` or ``("error", type, message)`` of one step with ``action`` after two good ones."""
    env.reset(seed=0)
    env.step(np.zeros(4))
    env.step(np.full(4, 0.25))
    try:
        obs, reward, *_ = env.step(action)
    except Exception as exc:  # noqa: BLE001 - the point is to compare whatever happens
        return "error", type(exc), str(exc)
    return "ok", obs, reward


NONCONTIGUOUS = np.array([0.1, 9.0, 0.2, 9.0, 0.3, 9.0, 0.4, 9.0])[::2]
READ_ONLY = np.array([0.1, 0.2, 0.3, 0.4])
READ_ONLY.flags.writeable = False


@pytest.mark.parametrize("action", [
    [0.5, np.nan, 0.5, 0.5], np.array([0.5, 0.5, 0.5, np.inf]), np.array([-np.inf, 0.5, 0.5, 0.5]),
    np.array([1.0 + 1e-12, 0.0, 0.0, 0.0]), np.array([-1e-300, 0.0, 0.0, 0.0]), [1e308, 0, 0, 0],
    [0.5, 0.5, 0.5], np.zeros(5), np.zeros((2, 4)), np.zeros((4, 1)), np.float64(0.5), None, "full",
    ["a", "b", "c", "d"], [1j, 0, 0, 0], {"a": 1}, object(),
])
def test_a_bad_action_fails_alike_on_both_engines(envs, action):
    fast, slow = (outcome(envs[e], action) for e in ENGINES)
    assert fast[0] == slow[0] == "error"
    assert fast[1] is slow[1] is ControllerError and fast[2] == slow[2]
    assert "'SemiActiveEnv action' at tick 2 (t = 0.0020 s)" in fast[2] and "\n" not in fast[2]
    # Nothing changed: the episode goes on from tick 2, the same on both engines.
    a, b = (envs[e].step(np.full(4, 0.5))[0] for e in ENGINES)
    assert_same(envs, a, b)
    assert a[0] == pytest.approx(0.003)


@pytest.mark.parametrize("action", [
    np.array([0, 1, 1, 0]), np.array([True, False, True, False]), np.array([0.0, 1.0, 0.5, 0.25], dtype=np.float32),
    [0.0, 1.0, 0.5, 0.25], (0.0, 1.0, 0.5, 0.25), NONCONTIGUOUS, READ_ONLY, np.array([-0.0, 0.0, 1.0, 1.0]),
    [np.float32(0.1), 0.2, np.int8(0), 1], np.array([0.1, 0.2, 0.3, 0.4], dtype=">f8"),
    np.array([[0.1, 0.2, 0.3, 0.4]])[0], np.array([0.1, 0.2, 0.3, 0.4]).view(np.recarray),
])
def test_an_action_the_loop_converts_is_accepted_alike_on_both_engines(envs, action):
    fast, slow = (outcome(envs[e], action) for e in ENGINES)
    assert fast[0] == slow[0] == "ok"
    assert_same(envs, fast[1], slow[1])
    assert_same(envs, fast[2], slow[2])


def test_the_returned_arrays_are_the_callers(envs):
    """Writing into an observation or an info array returned changes nothing the env does next."""
    env = envs["auto"]
    runs = []
    for scribble in (False, True):
        obs, _ = env.reset(seed=0)
        if scribble:
            obs[:] = np.nan
        rows = []
        for _ in range(50):
            new, reward, _, _, info = env.step(np.full(4, 0.5))
            rows.append(np.concatenate([new, info["damper_force"], [reward, info["acc"]]]))
            if scribble:
                new[:] = np.nan
                info["damper_force"][:] = np.nan
        runs.append(np.array(rows))
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("engine", ENGINES)
def test_stepping_after_the_end_or_before_a_reset_is_refused(scen, engine):
    env = SemiActiveEnv(scenarios=scen, plant_kind="analytic", engine=engine)
    with pytest.raises(ParameterError, match=r"call reset\(\) first"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(4))
        steps += 1
        done = term or trunc
    assert trunc and steps == env._ep.config.scenario.n_ticks + 1
    for _ in range(2):  # refused every time, and a bad action after the end too
        with pytest.raises(ParameterError, match="the episode has not started or has ended"):
            env.step(np.zeros(4))
    with pytest.raises(ParameterError, match="has ended"):
        env.step([np.nan] * 4)
    obs, info = env.reset(seed=0)  # a reset starts again
    assert obs[0] == 0.0 and info["engine"] == ("compiled" if engine == "auto" else "python")


@pytest.mark.parametrize("seed", [1.5, "3", -1, True, [1], np.float64(2.0), np.nan])
def test_odd_seeds_are_refused_alike(envs, seed):
    msgs = []
    for e in ENGINES:
        with pytest.raises(ParameterError, match=r"seed = .* is invalid: allowed None or an integer >= 0") as err:
            envs[e].reset(seed=seed)
        msgs.append(str(err.value))
    assert msgs[0] == msgs[1]


@pytest.mark.parametrize("seed", [0, np.uint64(2**64 - 1), 2**200, np.int8(3)])
def test_large_and_numpy_seeds_are_deterministic_on_both_engines(envs, seed):
    a, b = (envs[e].reset(seed=seed)[0] for e in ENGINES)
    assert_same(envs, a, b)
    np.testing.assert_array_equal(envs["auto"].reset(seed=seed)[0], a)


def test_a_bad_engine_is_refused_in_one_line(scen):
    for engine in ("compiled", "numba", None, 1):
        with pytest.raises(ParameterError, match=r"SemiActiveEnv.engine = .* is invalid: allowed one of 'auto', "
                                                 r"'python'"):
            SemiActiveEnv(scenarios=scen, plant_kind="analytic", engine=engine)


def test_a_plant_without_a_compiled_form_steps_in_python(scen, monkeypatch):
    """A subclass overriding a method the compiled form stands in for has none: the env falls back to the
    Python path (and, the subclass stepping alike, gives the compiled env's numbers)."""
    from hoist_mj.sim import plants
    from hoist_mj.sim.analytic import AnalyticPlant

    class Mine(AnalyticPlant):
        def advance(self) -> None:
            super().advance()

    compiled = SemiActiveEnv(scenarios=scen, plant_kind="analytic")
    oa, ia = compiled.reset(seed=0)  # (the plant is built at the first reset)
    monkeypatch.setitem(plants._FACTORIES, "analytic", Mine)
    mine = SemiActiveEnv(scenarios=scen, plant_kind="analytic")
    ob, ib = mine.reset(seed=0)
    assert ia["engine"] == "compiled" and ib["engine"] == "python" and isinstance(mine._ep.plant, Mine)
    rng = np.random.default_rng(1)
    for _ in range(200):
        act = rng.uniform(0, 1, 4)
        oa, ra, *_ = compiled.step(act)
        ob, rb, *_ = mine.step(act)
    np.testing.assert_allclose(oa, ob, rtol=0, atol=1e-9)
    assert ra == pytest.approx(rb, abs=1e-9)
