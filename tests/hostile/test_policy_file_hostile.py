"""Hostile policy files and callables: a missing, unreadable or malformed .npz is refused naming the file and
the key; a callable that returns nonsense stops the run with the loop's message."""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers.policy import FORMAT, MLP, Policy
from hoist_mj.errors import ControllerError, InputFileError, ParameterError
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import loop


def good_arrays(seed=0) -> dict:
    rng = np.random.default_rng(seed)
    return {"format": np.array(FORMAT), "obs_offset": np.zeros(18), "obs_scale": np.ones(18),
            "weight_0": rng.normal(size=(8, 18)), "bias_0": np.zeros(8), "weight_1": rng.normal(size=(4, 8)),
            "bias_1": np.zeros(4), "activation": np.array("tanh"), "output": np.array("squash")}


def write(tmp_path, **changes):
    arrays = good_arrays()
    for k, v in changes.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    path = tmp_path / "p.npz"
    np.savez(path, **arrays)
    return path


def test_the_good_file_loads(tmp_path):
    assert isinstance(Policy(file=write(tmp_path)).net, MLP)


@pytest.mark.parametrize("changes, match", [
    ({"format": np.array("something-else")}, r"format = 'something-else' is invalid: allowed 'hoist-mj-mlp-policy-1'"),
    ({"format": None}, r"format = '' is invalid"),
    ({"obs_scale": None}, r"missing key\(s\) obs_scale"),
    ({"obs_offset": np.zeros(17)}, r"obs_offset has shape \(17,\): allowed \(18,\)"),
    ({"weight_0": np.zeros((8, 17))}, r"weight_0 has shape \(8, 17\): allowed \(n, 18\)"),
    ({"weight_1": np.zeros((4, 7))}, r"weight_1 has shape \(4, 7\): allowed \(n, 8\)"),
    ({"weight_1": np.zeros((3, 8)), "bias_1": np.zeros(3)}, r"the last layer gives 3 outputs: allowed 4"),
    ({"bias_0": np.zeros(7)}, r"bias_0 has shape \(7,\): allowed \(8,\)"),
    ({"bias_1": None}, r"bias_1 has shape \(0,\)"),
    ({"weight_0": np.full((8, 18), np.nan)}, r"weight_0 holds non-finite values \(NaN or inf\)"),
    ({"obs_scale": np.full(18, np.inf)}, r"obs_scale holds non-finite values"),
    ({"activation": np.array("sigmoid")}, r"activation = 'sigmoid' is invalid: allowed one of tanh, relu"),
    ({"output": np.array("softmax")}, r"output = 'softmax' is invalid: allowed one of squash, clip"),
    ({"weight_0": np.array(["a"] * 18 * 8).reshape(8, 18)}, r"weight_0 is not an array of numbers"),
])
def test_a_malformed_file_is_refused_naming_the_file_and_the_key(tmp_path, changes, match):
    path = write(tmp_path, **changes)
    with pytest.raises(ParameterError, match=match) as err:
        Policy(file=path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(InputFileError, match=r"policy file '.*nope.npz' not found"):
        controllers.make("policy", file=tmp_path / "nope.npz")
    with pytest.raises(InputFileError, match="not found"):
        Policy(file=tmp_path)  # a folder


@pytest.mark.parametrize("content", [b"", b"not a zip at all", b"PK\x03\x04truncated"])
def test_a_file_that_is_not_an_npz_is_refused(tmp_path, content):
    path = tmp_path / "p.npz"
    path.write_bytes(content)
    with pytest.raises(ParameterError, match=r"not a readable .npz file"):
        Policy(file=path)


def test_a_pickled_object_in_the_file_is_not_loaded(tmp_path):
    path = tmp_path / "p.npz"
    arrays = good_arrays()
    arrays["activation"] = np.array([{"evil": 1}], dtype=object)
    np.savez(path, **arrays)
    with pytest.raises(ParameterError, match="not a readable .npz file"):
        Policy(file=path)


def test_a_relative_path_from_another_folder(tmp_path, monkeypatch):
    write(tmp_path)
    monkeypatch.chdir(tmp_path)
    law = Policy(file="p.npz")
    monkeypatch.chdir("/")  # loaded once: moving on does not matter
    assert law(controllers.Observation(0.0, 0.0, np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4))).shape == (4,)


def test_a_file_edited_between_runs_is_read_when_the_law_is_made(tmp_path):
    path = write(tmp_path)
    a = Policy(file=path)
    path = write(tmp_path, bias_1=np.full(4, 5.0))
    b = Policy(file=path)
    obs = controllers.Observation(0.0, 0.0, np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4))
    assert not np.array_equal(a(obs), b(obs))


def test_file_and_fn_together_and_a_callable_that_is_not_one():
    with pytest.raises(ParameterError, match="not both"):
        Policy(file="x.npz", fn=lambda o: o[:4])
    with pytest.raises(ParameterError, match=r"Policy.fn = 3 is invalid: allowed a callable"):
        Policy(fn=3)
    with pytest.raises(ParameterError, match=r"controller 'policy': bad arguments \['path'\]"):
        controllers.make("policy", path="x.npz")


@pytest.mark.parametrize("returned, match", [
    (lambda o: np.full(4, np.nan), r"returned currents \[nan, nan, nan, nan\] A"),
    (lambda o: np.full(4, 2.0), r"allowed finite values in \[0.0, 1.0\] A"),
    (lambda o: np.zeros(3), r"returned shape \(3,\)"),
    (lambda o: "on", r"returned 'on'"),
])
def test_a_callable_returning_nonsense_stops_the_run_naming_the_tick(returned, match):
    cfg = with_overrides(default_config(), {"scenario.duration": 1.0})
    with pytest.raises(ControllerError, match=match) as err:
        loop.run(cfg, Policy(fn=returned), plant_kind="analytic")
    assert "controller 'policy' at tick 0" in str(err.value)
