"""models/hoist.xml is the plant every result comes from: the exported default model."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hoist_mj.cli import main
from hoist_mj.errors import OutputError
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import prototype_model

MODELS = Path(__file__).resolve().parents[2] / "models"
#: MuJoCo's MJCF writer prints 6 significant digits, so a saved number is within
#: 5e-6 of the built one, relative; anything beyond that is a different model.
XML_RTOL = 5e-6


def _arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {k: np.asarray(getattr(model, k)) for k in dir(model)
            if not k.startswith("_") and isinstance(getattr(model, k), np.ndarray)}


def _assert_same_model(a: mujoco.MjModel, b: mujoco.MjModel) -> None:
    arr_a, arr_b = _arrays(a), _arrays(b)
    assert arr_a.keys() == arr_b.keys()
    # A sphere site has one size (its radius); the writer drops the unused two.
    arr_a["site_size"], arr_b["site_size"] = arr_a["site_size"][:, 0], arr_b["site_size"][:, 0]
    for name, x in arr_a.items():
        if name.startswith("name_") or name == "names_map":
            continue  # where each name sits in the names buffer: element order, not the model
        y = arr_b[name]
        assert x.shape == y.shape, name
        if x.dtype.kind in "iub":
            np.testing.assert_array_equal(x, y, err_msg=name)
        elif x.dtype.kind == "f":
            np.testing.assert_allclose(y, x, rtol=XML_RTOL, atol=1e-12, err_msg=name)


def test_shipped_model_is_the_exported_default_plant():
    shipped = mujoco.MjModel.from_xml_path(str(MODELS / "hoist.xml"))
    _assert_same_model(prototype_model.build_model(default_config()), shipped)


def test_shipped_scene_is_the_scene_the_code_builds_and_steps_clean():
    scene = mujoco.MjModel.from_xml_path(str(MODELS / "scene.xml"))
    _assert_same_model(prototype_model.build_model(default_config(), scene=True), scene)
    data = mujoco.MjData(scene)
    mujoco.mj_resetDataKeyframe(scene, data, scene.key("rest").id)
    mujoco.mj_step(scene, data, 200)
    assert scene.camera("side") is not None and scene.geom("roller_1") is not None
    assert not any(w.number for w in data.warning)


def test_export_model_command_writes_the_model_of_a_config(tmp_path):
    cfg = tmp_path / "heavy.toml"
    cfg.write_text("[hoist]\nm = 12000.0\n[fault]\nheight = 0.01\n", encoding="utf-8")
    out = tmp_path / "heavy.xml"
    assert main(["export-model", "--config", str(cfg), "--out", str(out)]) == 0
    want = prototype_model.build_model(with_overrides(default_config(), {"hoist.m": 12000.0, "fault.height": 0.01}))
    _assert_same_model(want, mujoco.MjModel.from_xml_path(str(out)))
    assert mujoco.MjModel.from_xml_path(str(out)).body("container").mass[0] == 12000.0


def test_export_refuses_a_folder(tmp_path):
    with pytest.raises(OutputError, match="folder"):
        prototype_model.export_xml(default_config(), tmp_path)
