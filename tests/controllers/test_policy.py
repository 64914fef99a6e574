"""The policy law: the MLP of a policy file computes the network its docstring states, its compiled kernel equals
it to the last bit, a run on the fast engine equals the Python engine's, and a Python callable runs too."""

from __future__ import annotations

import math

import numpy as np
import pytest
from plants import make_obs

import controllers
from controllers.kernels import observation_array
from controllers.policy import MLP, Policy, observation_vector, shipped_file
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import loop
from hoist_mj.sim.plants import make_plant

#: Typical sizes of the inputs (s, m/s^2, m/s, m/s, m, m/s): the scales make them O(1).
SCALE = np.array([0.0, 3.0] + [20.0] * 8 + [200.0] * 4 + [20.0] * 4)


def random_mlp(seed=0, hidden=(16, 8), activation="tanh", output="squash", scale=SCALE) -> MLP:
    rng = np.random.default_rng(seed)
    sizes = (18, *hidden, 4)
    weights = [rng.normal(0, 1.0 / math.sqrt(a), (b, a)) for a, b in zip(sizes[:-1], sizes[1:])]
    biases = [rng.normal(0, 0.3, b) for b in sizes[1:]]
    return MLP(rng.normal(0, 0.01, 18), scale, weights, biases, activation, output)


def observations(rng, n):
    return [make_obs(acc=rng.normal(0, 0.3), v=rng.normal(0, 0.05, 4), vr=rng.normal(0, 0.05, 4),
                     deflection=rng.normal(0, 0.005, 4), deflection_rate=rng.normal(0, 0.05, 4), t=k * 1e-3)
            for k in range(n)]


@pytest.fixture
def policy_file(tmp_path):
    path = tmp_path / "p.npz"
    random_mlp().save(path)
    return path


def test_the_network_is_the_documented_one():
    """Against the formula written out independently (numpy's own tanh and matrix products)."""
    net = random_mlp(seed=1)
    for o in observations(np.random.default_rng(5), 50):
        x = observation_vector(o)
        h = (x - net.obs_offset) * net.obs_scale
        for w, b in zip(net.weights[:-1], net.biases[:-1]):
            h = np.tanh(w @ h + b)
        want = (np.tanh(net.weights[-1] @ h + net.biases[-1]) + 1) / 2
        np.testing.assert_allclose(net(x), want, rtol=0, atol=1e-14)  # round-off of two summation orders


def test_relu_and_clip_outputs():
    net = random_mlp(seed=2, activation="relu", output="clip")
    x = observation_vector(make_obs(acc=0.2, v=(0.05, -0.02, 0.01, 0.0), vr=(0.01, 0.02, -0.03, 0.04)))
    h = (x - net.obs_offset) * net.obs_scale
    for w, b in zip(net.weights[:-1], net.biases[:-1]):
        h = np.maximum(w @ h + b, 0.0)
    np.testing.assert_allclose(net(x), np.clip(net.weights[-1] @ h + net.biases[-1], 0, 1), atol=1e-14)


def test_the_observation_vector_is_the_kernels_layout():
    for o in observations(np.random.default_rng(6), 5):
        np.testing.assert_array_equal(observation_vector(o), observation_array(o))


@pytest.mark.parametrize("activation, output", [("tanh", "squash"), ("relu", "clip"), ("tanh", "clip")])
def test_the_kernel_equals_the_python_law_to_the_bit(tmp_path, activation, output):
    path = tmp_path / "p.npz"
    random_mlp(seed=3, activation=activation, output=output).save(path)
    law = Policy(file=path)
    spec = law.kernel()
    assert spec is not None and spec.reads_acc
    step = spec.stepper()
    obs = observations(np.random.default_rng(7), 300)
    got = np.array([step(observation_array(o)) for o in obs])
    want = np.array([law(o) for o in obs])
    np.testing.assert_array_equal(got, want)
    assert want.std() > 0.05 and np.all((want >= 0) & (want <= 1))


def test_an_input_with_scale_zero_never_enters(tmp_path):
    """The acceleration dropped (scale 0): the law does not read it, and the NaN the compiled tick leaves
    there stays out of the network."""
    path = tmp_path / "p.npz"
    scale = SCALE.copy()
    scale[1] = 0.0
    random_mlp(seed=4, scale=scale).save(path)
    law = Policy(file=path)
    spec = law.kernel()
    assert not spec.reads_acc
    o = make_obs(acc=0.5, v=(0.05, -0.02, 0.01, 0.0))
    arr = observation_array(o)
    arr[1] = math.nan
    np.testing.assert_array_equal(spec.stepper()(arr), law(o))
    assert np.all(np.isfinite(law(o)))


def test_save_and_load_round_trip(policy_file):
    a, b = random_mlp(), MLP.load(policy_file)
    for w1, w2 in zip(a.weights + a.biases, b.weights + b.biases):
        np.testing.assert_array_equal(w1, w2)
    assert (b.activation, b.output) == ("tanh", "squash")


def test_a_run_on_the_compiled_engine_equals_the_python_engine(policy_file):
    cfg = with_overrides(default_config(), {"scenario.duration": 1.5})
    plant = make_plant(cfg, "prototype")
    fast = loop.run(cfg, controllers.make("policy", cfg, file=policy_file), plant)
    slow = loop.run(cfg, controllers.make("policy", cfg, file=policy_file), plant, engine="python")
    assert fast.meta["engine"] == "compiled" and slow.meta["engine"] == "python"
    for sig in slow.signals:
        np.testing.assert_array_equal(fast[sig], slow[sig], err_msg=sig)
    assert slow["current"].std() > 0.01  # the policy does something


def test_a_python_callable_runs_on_the_python_engine(policy_file):
    cfg = with_overrides(default_config(), {"scenario.duration": 1.5})
    net = MLP.load(policy_file)
    calls = []

    def fn(obs):
        calls.append(obs.shape)
        return net(obs)

    law = Policy(fn=fn)
    assert law.kernel() is None
    res = loop.run(cfg, law)
    ref = loop.run(cfg, Policy(file=policy_file), engine="python")
    assert res.meta["engine"] == "python" and calls[0] == (18,) and len(calls) == cfg.scenario.n_ticks + 1
    np.testing.assert_array_equal(res["current"], ref["current"])


def test_the_shipped_file_follows_the_hardware():
    from hoist_mj.cli.benchmark_cmd import realism
    from hoist_mj.model.config_io import config_from_dict, config_to_dict, merge_sections

    ideal = default_config()
    real = config_from_dict(merge_sections(config_to_dict(ideal), realism("realistic")))
    assert shipped_file(ideal).name == "ideal.npz" and shipped_file(None).name == "ideal.npz"
    assert shipped_file(real).name == "realistic.npz"
    assert controllers.make("policy", real).file == shipped_file(real)
    assert controllers.tuning_space("policy") == {}  # the benchmark runs it with nothing to tune


@pytest.mark.slow
@pytest.mark.parametrize("label", ["ideal", "realistic"])
def test_the_shipped_policies_reproduce_their_leaderboard_rows(label):
    """Every held-out number of the policy's leaderboard row (recorded by scripts/policy_rows.py from the
    benchmark run) reproduces from controllers.make("policy", config) and cosim.run."""
    import hashlib
    import json

    from controllers.policy import SHIPPED
    from hoist_mj.cli.benchmark_cmd import realism
    from hoist_mj.model.config_io import config_from_dict, merge_sections
    from hoist_mj.studies.benchmark import load_scenarios
    from hoist_mj.studies.metrics import summarize, window_mask

    meta = json.loads(SHIPPED[label].with_suffix(".json").read_text(encoding="utf-8"))
    row = meta["leaderboard"]
    assert row["policy_sha256"] == hashlib.sha256(SHIPPED[label].read_bytes()).hexdigest(), "retrained: rerun"
    assert row["realism"] == realism(label) and row["plant"] == "prototype"
    held = load_scenarios(None).heldout
    assert sorted(row["heldout"]) == sorted(held)
    for name, want in row["heldout"].items():
        cfg = config_from_dict(merge_sections(held[name], realism(label)))
        law = controllers.make("policy", cfg)
        assert law.file == SHIPPED[label]
        res = loop.run(cfg, law)
        m = summarize(res, cfg)
        peak = float(np.max(np.abs(res["acc"][window_mask(res.t, cfg)])))
        for key, got in (("rms", m["rms"]), ("max", m["max"]), ("peak", peak), ("chatter", m["chatter"]),
                         ("damper_energy", m["damper_energy"])):
            assert got == pytest.approx(want[key], rel=1e-9), (name, key)
