"""The Gymnasium environment: the checker passes, vector envs run, a law's actions reproduce its cosim.run,
the return is minus the benchmark's score, resets are deterministic, contact loss and divergence terminate."""

from __future__ import annotations

import os
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import controllers
import hoist_mj.envs
from controllers import Observation
from hoist_mj.envs import ENV_ID, FaultDistribution, SemiActiveEnv
from hoist_mj.envs.episodes import merge
from hoist_mj.errors import PrototypeDiverged
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.sim import loop
from hoist_mj.sim.contact import RIM_BOUNCE_MAX_S
from hoist_mj.studies import benchmark

SCENARIOS = """
[train.step]
scenario = { duration = 2.5 }
[train.bump_b]
faults = [ { kind = "bump", side = "B", position = 8.5, height = 0.015, length = 0.4 } ]
scenario = { duration = 2.5, speed = 7.0 }
[heldout.step_slow]
scenario = { duration = 3.0, speed = 7.0 }
"""


@pytest.fixture(scope="module")
def scen(tmp_path_factory):
    f = tmp_path_factory.mktemp("env") / "scen.toml"
    f.write_text(SCENARIOS, encoding="utf-8")
    return f


def as_observation(obs: np.ndarray) -> Observation:
    return Observation(t=obs[0], acc=obs[1], v=obs[2:6], vr=obs[6:10], deflection=obs[10:14],
                       deflection_rate=obs[14:18])


def drive(env, law, scenario: str, seed: int | None = None):
    """Run one episode of ``env`` with ``law`` choosing from the env's observations; per-step records."""
    law.reset()
    obs, _ = env.reset(seed=seed, options={"scenario": scenario})
    rows = {"obs": [], "action": [], "acc": [], "damper_force": [], "reward": []}
    while True:
        action = np.asarray(law(as_observation(obs)), dtype=float)
        rows["obs"].append(obs)
        rows["action"].append(action)
        obs, reward, term, trunc, info = env.step(action)
        rows["acc"].append(info["acc"])
        rows["damper_force"].append(info["damper_force"])
        rows["reward"].append(reward)
        if term or trunc:
            return {k: np.array(v) for k, v in rows.items()}, info, term, trunc


@pytest.mark.slow
def test_registered_on_import_and_made_by_id():
    assert ENV_ID in gymnasium.registry and hoist_mj.envs.ENV_ID == "hoist_mj/SemiActive-v0"
    # A fresh interpreter: Gymnasium imports the module named before the colon, which registers the env.
    code = ("import gymnasium; env = gymnasium.make('hoist_mj.envs:hoist_mj/SemiActive-v0'); "
            "obs, info = env.reset(seed=0); print(obs.shape, env.action_space)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "(18,)" in r.stdout and "Box(0.0, 1.0, (4,), float64)" in r.stdout


def test_gymnasium_env_checker_passes(scen):
    env = SemiActiveEnv(scenarios=scen)
    check_env(env, skip_render_check=True)  # every warning is an error in this suite (pyproject)
    env.close()


def test_the_checker_passes_on_realistic_hardware_and_the_analytic_plant(scen):
    for kwargs in ({"hardware": "realistic"}, {"plant_kind": "analytic"}):
        env = SemiActiveEnv(scenarios=scen, **kwargs)
        check_env(env, skip_render_check=True)
        env.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_a_vector_env_of_two_runs(scen, mode):
    envs = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, scenarios=str(scen))
    try:
        obs, info = envs.reset(seed=3)
        assert obs.shape == (2, 18) and envs.action_space.shape == (2, 4)
        for _ in range(20):
            obs, reward, term, trunc, info = envs.step(np.full((2, 4), 0.5))
        assert obs.shape == (2, 18) and reward.shape == (2,) and np.all(np.isfinite(obs))
        assert not term.any() and not trunc.any()
        # Seeded: the same seed gives the same observations again.
        again, _ = envs.reset(seed=3)
        first, _ = envs.reset(seed=3)
        np.testing.assert_array_equal(again, first)
    finally:
        envs.close()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fuzzy_skyhook", "pid"])
@pytest.mark.parametrize("hardware", ["ideal", "realistic"])
def test_a_laws_actions_reproduce_its_cosim_run(scen, name, hardware):
    """The env is the loop's parts stepped by hand: bit for bit the Python engine's run (and, on ideal hardware,
    the compiled engine's to 1e-9, the tolerance the suite holds the two engines to)."""
    env = SemiActiveEnv(scenarios=scen, hardware=hardware)
    cfg_dict = env.source.fixed["step"]
    cfg = config_from_dict(cfg_dict)
    law = controllers.make(name, cfg)
    rows, info, term, trunc = drive(env, law, "step")
    assert trunc and not term and len(rows["acc"]) == cfg.scenario.n_ticks + 1
    res = loop.run(cfg, controllers.make(name, cfg), engine="python")
    np.testing.assert_array_equal(rows["acc"], res["acc"])
    np.testing.assert_array_equal(rows["action"], res["current"])
    np.testing.assert_array_equal(rows["damper_force"], res["damper_force"])
    obs = rows["obs"]
    np.testing.assert_array_equal(obs[:, 0], res.t)
    if hardware == "ideal":  # the controller sees the plant's own values, recorded by the run
        np.testing.assert_array_equal(obs[:, 2:6], res["container_v_at_shoe"])
        np.testing.assert_array_equal(obs[:, 6:10], res["container_v_at_shoe"] - res["shoe_v"])
        np.testing.assert_array_equal(obs[:, 10:14], res["deflection"])
        np.testing.assert_array_equal(obs[:, 14:18], res["deflection_rate"])
        fast = loop.run(cfg, controllers.make(name, cfg))
        assert fast.meta["engine"] == "compiled"
        np.testing.assert_allclose(rows["acc"], fast["acc"], rtol=0, atol=1e-9)
    else:  # the sensors stand between: what the controller saw is not the truth
        assert not np.array_equal(obs[:, 6:10], res["container_v_at_shoe"] - res["shoe_v"])


@pytest.mark.slow
def test_the_return_is_minus_the_benchmarks_score(scen):
    """Summed over an episode, the per-tick reward is minus the run's benchmark score (computed independently by
    the benchmark from a cosim.run of the law and of no control)."""
    env = SemiActiveEnv(scenarios=scen)
    for scenario in env.scenario_names:
        cfg_dict = env.source.fixed[scenario]
        rows, info, _, _ = drive(env, controllers.make("skyhook"), scenario)
        law = benchmark.evaluate(benchmark.Evaluation("skyhook", (), scenario, cfg_dict))
        none = benchmark.evaluate(benchmark.Evaluation("none", (), scenario, cfg_dict))
        expected = benchmark.score(law, none)
        assert info["score"] == pytest.approx(expected, rel=1e-12)
        assert rows["reward"].sum() == pytest.approx(-expected, rel=1e-12)
        first = env._ep.reward.first  # nothing before the window counts
        assert np.all(rows["reward"][:first] == 0.0) and np.all(rows["reward"][first:] <= 0.0)


@pytest.mark.slow
def test_the_penalties_sum_to_the_runs_chatter_and_energy(scen):
    from hoist_mj.studies.metrics import summarize

    plain = SemiActiveEnv(scenarios=scen)
    chat = SemiActiveEnv(scenarios=scen, chatter_penalty=1.0)
    energy = SemiActiveEnv(scenarios=scen, energy_penalty=1.0)
    base, _, _, _ = drive(plain, controllers.make("skyhook"), "step")
    with_chatter, _, _, _ = drive(chat, controllers.make("skyhook"), "step")
    with_energy, _, _, _ = drive(energy, controllers.make("skyhook"), "step")
    cfg = config_from_dict(plain.source.fixed["step"])
    res = loop.run(cfg, "skyhook")
    m = summarize(res, cfg)
    assert base["reward"].sum() - with_chatter["reward"].sum() == pytest.approx(m["chatter"], rel=1e-9)
    # Energy by the rectangle rule over the ticks (the benchmark's damper_energy is the trapezoid: within 1 %).
    rect = float(np.sum(res["damper_force"] * res["deflection_rate"]) * cfg.scenario.control_period)
    assert base["reward"].sum() - with_energy["reward"].sum() == pytest.approx(rect, rel=1e-9)
    assert rect == pytest.approx(m["damper_energy"], rel=1e-2)


def test_reset_with_a_seed_is_deterministic(scen):
    a, b = SemiActiveEnv(scenarios=scen), SemiActiveEnv(scenarios=scen)
    names = set()
    for seed in range(6):
        oa, ia = a.reset(seed=seed)
        ob, ib = b.reset(seed=seed)
        assert ia["scenario"] == ib["scenario"]
        names.add(ia["scenario"])
        np.testing.assert_array_equal(oa, ob)
        rng = np.random.default_rng(seed)
        for _ in range(30):
            act = rng.uniform(0, 1, 4)
            np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])
    assert names == {"step", "bump_b"}  # both training scenarios are drawn; the held-out one never


def test_fault_distribution_episodes_are_seeded():
    dist = FaultDistribution(duration=2.5, kinds=("step", "bump"))
    env = SemiActiveEnv(faults=dist, plant_kind="analytic")
    drawn = [env.reset(seed=s)[1]["scenario"] for s in (1, 1, 2)]
    assert drawn[0] == drawn[1] and drawn[0] != drawn[2]
    cfg = env._ep.config
    assert cfg.scenario.duration == 2.5 and cfg.faults[0].kind in ("step", "bump")
    assert 8000.0 <= cfg.hoist.m <= 13000.0 and 6.0 <= cfg.scenario.speed <= 12.0
    assert cfg.hoist.J / cfg.hoist.m == pytest.approx(config_from_dict({}).hoist.J / config_from_dict({}).hoist.m)


def test_randomized_noise_draws_the_sensor_seed_from_the_episode_seed(scen):
    env = SemiActiveEnv(scenarios=scen, hardware="realistic", randomize_noise=True)
    env.reset(seed=1, options={"scenario": "step"})
    s1 = env._ep.config.scenario.sensors.seed
    env.reset(seed=1, options={"scenario": "step"})
    assert env._ep.config.scenario.sensors.seed == s1
    env.reset(seed=2, options={"scenario": "step"})
    assert env._ep.config.scenario.sensors.seed != s1


def test_a_contact_loss_ends_the_episode_with_terminated(tmp_path):
    """A 20 mm step away from the rollers lifts them off on the default plant (README, validation); the env
    stops when a loss has outlasted a rim bounce, at the time and shoe the run's own events give."""
    f = tmp_path / "away.toml"
    f.write_text('[train.away]\nfaults = [ { kind = "step", side = "A", position = 8.5, height = -0.02 } ]\n'
                 'scenario = { duration = 3.0 }\n[heldout.x]\nscenario = { duration = 3.0 }\n', encoding="utf-8")
    env = SemiActiveEnv(scenarios=f)
    rows, info, term, trunc = drive(env, controllers.make("passive_off"), "away")
    assert term and not trunc and info["event"] == "contact lost"
    cfg = config_from_dict(env.source.fixed["away"])
    res = loop.run(cfg, "passive_off")
    real = [c for c in res.meta["events"]["contact_losses"] if c["duration_s"] > RIM_BOUNCE_MAX_S]
    assert real, "the scenario must lose contact for this test to mean anything"
    first = min(real, key=lambda c: c["start_s"])
    assert info["t"] == pytest.approx(first["start_s"] + RIM_BOUNCE_MAX_S, abs=1e-9)
    assert info["shoe"] == first["shoe"]
    assert rows["reward"][-1] <= -env.failure_penalty


def test_a_divergence_ends_the_episode_with_terminated(scen, monkeypatch):
    # The Python path (its plant.advance replaced); a real divergence on the compiled path:
    # tests/envs/test_env_compiled.py.
    env = SemiActiveEnv(scenarios=scen, engine="python")
    env.reset(seed=0, options={"scenario": "step"})
    for _ in range(10):
        env.step(np.zeros(4))

    def boom():
        raise PrototypeDiverged("prototype diverged at t = 0.0100 s: x_c = 1 m")

    monkeypatch.setattr(env._ep.plant, "advance", boom)
    obs, reward, term, trunc, info = env.step(np.zeros(4))
    assert term and not trunc and info["event"] == "diverged" and "x_c = 1 m" in info["message"]
    assert np.all(np.isfinite(obs)) and reward <= -1.0


def test_the_observation_is_the_compiled_laws_layout():
    from controllers.kernels import OBS_ACC, OBS_DEFLECTION, OBS_DEFLECTION_RATE, OBS_SIZE, OBS_T, OBS_V, OBS_VR
    from hoist_mj.envs.semi_active import OBSERVATION_FIELDS

    names = [n for n, _ in OBSERVATION_FIELDS]
    assert len(names) == OBS_SIZE
    for offset, field in ((OBS_T, "t"), (OBS_ACC, "acc"), (OBS_V, "v_1"), (OBS_VR, "vr_1"),
                          (OBS_DEFLECTION, "deflection_1"), (OBS_DEFLECTION_RATE, "deflection_rate_1")):
        assert names[offset] == field


@pytest.mark.slow
def test_rgb_array_rendering_uses_the_renderer(scen):
    """Offscreen, in a subprocess: MuJoCo picks its OpenGL backend when first imported."""
    code = (f"import gymnasium, hoist_mj.envs, numpy as np\n"
            f"env = gymnasium.make('hoist_mj/SemiActive-v0', scenarios={str(scen)!r}, render_mode='rgb_array',"
            f" render_width=96, render_height=64)\n"
            "env.reset(seed=0)\n"
            "for _ in range(5): env.step(np.ones(4))\n"
            "img = env.render()\n"
            "print(img.shape, img.dtype, int(img.std() > 1))\n"
            "env.close()\n")
    env = {**os.environ}
    env.setdefault("MUJOCO_GL", "egl")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["(64,", "96,", "3)", "uint8", "1"]


def test_hardware_sections_are_the_benchmarks(scen):
    from hoist_mj.cli.benchmark_cmd import realism

    env = SemiActiveEnv(scenarios=scen, hardware="realistic")
    cfg = env.source.fixed["step"]
    assert cfg == merge(benchmark.load_scenarios(scen).train["step"], realism("realistic"))
