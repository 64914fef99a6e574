"""The environment's compiled step (one numba call per step) against its Python path, the reference.

Over whole episodes with a fixed action sequence, the two engines give the same observations, rewards,
ends and infos: on the MuJoCo prototype to the last bit (the same MuJoCo calls in the same order, the same
kernels as the compiled loop), on the analytic model within 1e-9 (forces: of their largest magnitude; the
compiled loop's products are written out as loops, numpy's go through BLAS: they differ in round-off,
measured <= 3e-14 in observations, rewards and accelerations, 3e-10 N in forces of ~1 kN).  Also: law-driven episodes
reproduce the compiled ``cosim.run``, resets restore every stage's state, and contact loss and a real
divergence end the episode with ``terminated`` and the event in ``info`` on both engines.
"""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers import Observation
from hoist_mj.envs import SemiActiveEnv
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.sim import loop

SCENARIOS = """
[train.step]
scenario = { duration = 2.0 }
[train.bend]
faults = [ { kind = "bend", side = "B", position = 8.5, amplitude = 0.012, length = 5.0 } ]
scenario = { duration = 2.0 }
[heldout.other]
scenario = { duration = 2.0, speed = 7.0 }
"""
#: The analytic model's two engines differ in round-off only (see the module docstring).
ANALYTIC_ATOL = 1e-9


@pytest.fixture(scope="module")
def scen(tmp_path_factory):
    f = tmp_path_factory.mktemp("env_compiled") / "scen.toml"
    f.write_text(SCENARIOS, encoding="utf-8")
    return f


def episode(env, scenario: str, actions, seed: int = 0):
    """One episode of ``env`` playing ``actions`` in turn (cycled): observations, rewards, infos, the end."""
    obs, info0 = env.reset(seed=seed, options={"scenario": scenario})
    rows, rewards, infos = [obs], [], []
    k = 0
    while True:
        obs, reward, term, trunc, info = env.step(actions[k % len(actions)])
        k += 1
        rows.append(obs)
        rewards.append(reward)
        infos.append(info)
        if term or trunc:
            return {"obs": np.array(rows), "reward": np.array(rewards), "infos": infos, "end": (term, trunc),
                    "engine": info0["engine"]}


def assert_same(a: dict, b: dict, atol: float) -> None:
    assert a["end"] == b["end"] and len(a["reward"]) == len(b["reward"])
    check = np.testing.assert_array_equal if atol == 0 else (
        lambda x, y: np.testing.assert_allclose(x, y, rtol=0, atol=atol))
    check(a["obs"], b["obs"])
    check(a["reward"], b["reward"])
    check([i["acc"] for i in a["infos"]], [i["acc"] for i in b["infos"]])
    fa, fb = (np.array([i["damper_force"] for i in r["infos"]]) for r in (a, b))
    # Forces (N, up to ~2 kN) within atol of their largest magnitude, as the loop's tests hold signals
    # (measured on the analytic model: 3e-10 N).
    np.testing.assert_allclose(fa, fb, rtol=0, atol=atol * max(1.0, float(np.max(np.abs(fb)))))
    np.testing.assert_array_equal([i["t"] for i in a["infos"]], [i["t"] for i in b["infos"]])
    last_a, last_b = a["infos"][-1], b["infos"][-1]
    assert set(last_a) == set(last_b)
    check(last_a["score"], last_b["score"])
    for key in set(last_a) - {"t", "acc", "damper_force", "score"}:
        assert last_a[key] == last_b[key], key


ACTIONS = np.random.default_rng(7).uniform(0.0, 1.0, (997, 4))  # a prime: the sequence does not align with ticks


@pytest.mark.parametrize("plant", ["prototype", "analytic"])
@pytest.mark.parametrize("hardware", ["ideal", "realistic"])
@pytest.mark.parametrize("scenario", ["step", "bend"])
def test_the_compiled_step_equals_the_python_path_over_an_episode(scen, plant, hardware, scenario):
    kwargs = {"scenarios": scen, "plant_kind": plant, "hardware": hardware, "chatter_penalty": 0.3,
              "energy_penalty": 1e-4}
    fast, slow = SemiActiveEnv(**kwargs), SemiActiveEnv(engine="python", **kwargs)
    a, b = episode(fast, scenario, ACTIONS), episode(slow, scenario, ACTIONS)
    assert a["engine"] == "compiled" and b["engine"] == "python"
    assert a["end"] == (False, True) and len(a["reward"]) == fast._ep.config.scenario.n_ticks + 1
    if scenario == "bend" and plant == "prototype":  # the guide window: a tick set up in Python between calls
        assert fast._ep.ticks._prepare == 1
    assert_same(a, b, 0.0 if plant == "prototype" else ANALYTIC_ATOL)


@pytest.mark.parametrize("plant", ["prototype", "analytic"])
def test_the_squared_reward_compiled_equals_the_python_path(scen, plant):
    kwargs = {"scenarios": scen, "plant_kind": plant, "reward": "squared"}
    a = episode(SemiActiveEnv(**kwargs), "step", ACTIONS)
    b = episode(SemiActiveEnv(engine="python", **kwargs), "step", ACTIONS)
    assert_same(a, b, 0.0 if plant == "prototype" else ANALYTIC_ATOL)
    assert np.all(a["reward"] < 0.0)  # dense: every tick counts


def as_observation(obs: np.ndarray) -> Observation:
    return Observation(t=obs[0], acc=obs[1], v=obs[2:6], vr=obs[6:10], deflection=obs[10:14],
                       deflection_rate=obs[14:18])


@pytest.mark.parametrize("plant", ["prototype", "analytic"])
@pytest.mark.parametrize("hardware", ["ideal", "realistic"])
def test_a_laws_currents_through_the_compiled_step_reproduce_the_compiled_cosim_run(scen, plant, hardware):
    """An independent reference: ``cosim.run`` on the compiled engine (the law chosen inside the loop)."""
    env = SemiActiveEnv(scenarios=scen, plant_kind=plant, hardware=hardware)
    cfg = config_from_dict(env.source.fixed["step"])
    law = controllers.make("pid", cfg)
    law.reset()
    obs, info = env.reset(seed=0, options={"scenario": "step"})
    assert info["engine"] == "compiled"
    acc, force, current = [], [], []
    while True:
        action = np.asarray(law(as_observation(obs)), dtype=float)
        current.append(action)
        obs, _, term, trunc, info = env.step(action)
        acc.append(info["acc"])
        force.append(info["damper_force"])
        if term or trunc:
            break
    res = loop.run(cfg, controllers.make("pid", cfg), plant_kind=plant)
    assert res.meta["engine"] == "compiled"
    tol = {"rtol": 0, "atol": 0.0 if plant == "prototype" else ANALYTIC_ATOL}
    np.testing.assert_allclose(acc, res["acc"], **tol)
    np.testing.assert_allclose(current, res["current"], **tol)
    np.testing.assert_allclose(force, res["damper_force"], atol=tol["atol"] * 1e3, rtol=0)  # N: ~1e3 larger


@pytest.mark.parametrize("plant", ["prototype", "analytic"])
def test_a_reset_mid_episode_restores_every_stage(scen, plant):
    """Damper lag, sensor chain (its noise row and estimator) and the monitor (score, chatter) start afresh."""
    kwargs = {"scenarios": scen, "plant_kind": plant, "hardware": "realistic", "chatter_penalty": 0.5}
    used, fresh = SemiActiveEnv(**kwargs), SemiActiveEnv(**kwargs)
    used.reset(seed=0, options={"scenario": "step"})
    for k in range(300):
        used.step(ACTIONS[k])
    a, b = episode(used, "step", ACTIONS[::-1]), episode(fresh, "step", ACTIONS[::-1])
    assert_same(a, b, 0.0)


def test_seeded_resets_draw_the_same_episodes_on_both_engines(scen):
    fast, slow = SemiActiveEnv(scenarios=scen), SemiActiveEnv(scenarios=scen, engine="python")
    for seed in (0, 1, 2**63 + 5, 12345678901234567890):
        oa, ia = fast.reset(seed=seed)
        ob, ib = slow.reset(seed=seed)
        assert ia["scenario"] == ib["scenario"]
        np.testing.assert_array_equal(oa, ob)
        for k in range(20):
            np.testing.assert_array_equal(fast.step(ACTIONS[k])[0], slow.step(ACTIONS[k])[0])


def test_a_contact_loss_terminates_both_engines_at_the_same_tick_and_shoe(tmp_path):
    f = tmp_path / "away.toml"
    f.write_text('[train.away]\nfaults = [ { kind = "step", side = "A", position = 8.5, height = -0.02 } ]\n'
                 'scenario = { duration = 3.0 }\n[heldout.x]\nscenario = { duration = 3.0 }\n', encoding="utf-8")
    zero = [np.zeros(4)]
    a = episode(SemiActiveEnv(scenarios=f), "away", zero)
    b = episode(SemiActiveEnv(scenarios=f, engine="python"), "away", zero)
    assert a["end"] == (True, False) and a["infos"][-1]["event"] == "contact lost"
    assert a["infos"][-1]["shoe"] in (1, 2, 3, 4) and a["reward"][-1] <= -1.0
    assert_same(a, b, 0.0)


def test_a_prototype_divergence_terminates_both_engines_with_the_plants_message(scen, tmp_path, monkeypatch):
    """A real one: a rim of 1e-12 kg is stiffer than the step resolves, MuJoCo warns (bad qacc) and resets."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here
    runs = []
    for engine in ("auto", "python"):
        env = SemiActiveEnv(scenarios=scen, engine=engine)
        env.reset(seed=0, options={"scenario": "step"})
        model = env._ep.plant.model
        rim = model.body("roller_1").id
        model.body_mass[rim] = model.body_inertia[rim] = 1e-12
        runs.append(episode_from_here(env, ACTIONS))
    (ta, ra, ia, ka), (tb, rb, ib, kb) = runs
    assert ta == tb == (True, False) and ka == kb
    assert ia["event"] == ib["event"] == "diverged" and ia["message"] == ib["message"]
    assert "prototype diverged by t = " in ia["message"] and "mjWARN_BADQACC" in ia["message"]
    assert ra == rb and ra <= -1.0


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_an_analytic_divergence_terminates_both_engines_with_the_plants_message(scen):
    """A NaN in the guide excitation at tick 700 enters the state advanced to tick 700 (as in the loop's test):
    the Python plant reads it from its sampled excitation, the compiled one from the excitation's terms."""
    runs = []
    for engine in ("auto", "python"):
        env = SemiActiveEnv(scenarios=scen, plant_kind="analytic", engine=engine)
        env.reset(seed=0, options={"scenario": "step"})
        if engine == "auto":
            env._ep.ticks._inputs["E"][699, 0] = np.nan  # E[k] = Gw0 w_k + Gw1 w_(k+1): w_700 enters at k = 699
        else:
            env._ep.plant._W_all[700, 0] = np.nan
        runs.append(episode_from_here(env, ACTIONS))
    (ta, ra, ia, ka), (tb, rb, ib, kb) = runs
    assert ta == tb == (True, False) and ka == kb == 700
    assert ia["message"] == ib["message"] == "analytic model diverged at t = 0.7000 s (non-finite state)"
    assert ra == pytest.approx(rb, abs=ANALYTIC_ATOL)


def episode_from_here(env, actions):
    """Step the episode already reset to its end: ``(end, last reward, last info, steps)``."""
    k = 0
    while True:
        _, reward, term, trunc, info = env.step(actions[k % len(actions)])
        k += 1
        if term or trunc:
            return (term, trunc), reward, info, k


def test_without_the_flags_address_the_compiled_step_is_the_same(scen, monkeypatch):
    """Where the model's disable flags cannot be found, the substeps compute their sensors: the same episode."""
    from hoist_mj.sim import mujoco_api

    kwargs = {"scenarios": scen, "hardware": "realistic"}
    quiet = episode(SemiActiveEnv(**kwargs), "step", ACTIONS)
    monkeypatch.setattr(mujoco_api, "disableflags_address", lambda model: 0)
    env = SemiActiveEnv(**kwargs)
    loud = episode(env, "step", ACTIONS)
    assert env._ep.ticks.iw[0] != 0 and loud["engine"] == "compiled"
    from hoist_mj.kernels import prototype_loop as pl

    assert env._ep.ticks.iw[pl.I_FLAGS] == 0
    assert_same(quiet, loud, 0.0)
