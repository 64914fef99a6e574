"""Rerun recordings read back, and the offscreen animation."""

import os
import subprocess
import sys

import numpy as np
import pytest
import rerun as rr

from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import loop
from hoist_mj.views.recording import write_recording


def _rows_by_entity(path):
    rows = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.to_record_batch().num_rows
    return rows


def test_recording_holds_every_entity_with_one_sample_per_tick(tmp_path):
    cfg = with_overrides(default_config(), {"scenario.duration": 1.0})
    runs = {name: loop.run(cfg, name, plant_kind="analytic") for name in ("none", "skyhook")}
    path = write_recording(runs, cfg, tmp_path / "rec.rrd")
    rows = _rows_by_entity(path)
    n = cfg.scenario.n_ticks + 1
    for name in runs:
        for sig in ("acc", "x_c"):
            assert rows[f"/{name}/signals/{sig}"] == n
        for i in range(1, 5):
            for sig in ("current", "damper_force", "deflection", "roller_force"):
                assert rows[f"/{name}/signals/shoe{i}/{sig}"] == n
            assert rows[f"/{name}/scene/shoe{i}/damper_force"] == n
        # the static box plus one transform per tick
        assert rows[f"/{name}/scene/container"] == n + 1
    assert "/world/guides/A" in rows and "/world/guides/B" in rows


def test_recorded_values_are_the_true_signals(tmp_path):
    """The time series stay true whatever the 3D exaggeration."""
    cfg = with_overrides(default_config(), {"scenario.duration": 0.8})
    res = loop.run(cfg, "passive_on", plant_kind="analytic")
    path = write_recording({"passive_on": res}, cfg, tmp_path / "r.rrd", exaggeration=100.0)
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        if chunk.entity_path == "/passive_on/signals/acc":
            batch = chunk.to_record_batch()
            col = [c for c in batch.schema.names if "scalars" in c.lower()][0]
            values = np.concatenate([np.asarray(v, dtype=float) for v in batch.column(col).to_pylist()])
            times = batch.column("sim_time").cast("int64").to_numpy()
            order = np.argsort(times)
            np.testing.assert_allclose(values[order], res["acc"], rtol=0, atol=1e-12)
            np.testing.assert_array_equal(times[order], np.round(res.t * 1e9).astype(np.int64))
            break
    else:
        pytest.fail("no acceleration series in the recording")


def test_bad_exaggeration_refused(tmp_path):
    cfg = with_overrides(default_config(), {"scenario.duration": 0.5})
    res = loop.run(cfg, "none", plant_kind="analytic")
    with pytest.raises(ValueError, match="exaggeration = 0 "):
        write_recording({"none": res}, cfg, tmp_path / "r.rrd", exaggeration=0)


@pytest.mark.slow
def test_render_writes_the_expected_number_of_frames(tmp_path):
    """Headless render in a subprocess (MuJoCo picks its GL when first imported)."""
    out = tmp_path / "anim.gif"
    cfg = tmp_path / "short.toml"
    cfg.write_text("[scenario]\nduration = 1.0\n")
    env = {**os.environ}
    env.setdefault("MUJOCO_GL", "egl")
    r = subprocess.run([sys.executable, "-m", "hoist_mj.cli", "render", "--config", str(cfg), "--out", str(out),
                        "--fps", "10", "--controller", "skyhook", "--width", "160", "--height", "120"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    from PIL import Image

    from hoist_mj.model.config_io import load_config

    # Default window: 0.3 s before first contact to the end of the 1 s run, at 10 fps.
    from hoist_mj.model.guide import first_contact_time
    c = load_config(cfg)
    t0 = max(0.0, first_contact_time(c.hoist, c.scenario) - 0.3)
    expected = len([k for k in range(0, 1001, 100) if t0 - 1e-9 <= k * 1e-3 <= 1.0])
    with Image.open(out) as img:
        assert img.n_frames == expected
        assert img.size == (160, 120)


def test_scene_model_steps_without_warnings():
    """The rendering scene (models/scene.xml: walls, lights, cameras) is the same
    plant: a controlled run on it raises no MuJoCo warning and matches the bare model."""
    from hoist_mj.sim.prototype import Prototype

    cfg = with_overrides(default_config(), {"scenario.duration": 1.0})
    scene = Prototype(cfg, scene=True)
    res = loop.run(cfg, "skyhook", scene)
    assert not scene.warnings()
    bare = loop.run(cfg, "skyhook", plant_kind="prototype")
    # Visual-only geoms (contype 0) cannot change the dynamics: identical arrays.
    np.testing.assert_array_equal(res["x_c"], bare["x_c"])


@pytest.mark.slow
def test_render_follows_a_curved_face(tmp_path):
    """A bump's guide is a window of boxes placed for each frame's height (GuideWindow.place without a
    tick): the render runs through it (it raised TypeError once) and draws the bump's frames."""
    out = tmp_path / "bump.gif"
    cfg = tmp_path / "bump.toml"
    cfg.write_text('[scenario]\nduration = 1.0\n[fault]\nkind = "bump"\nheight = 0.01\nlength = 0.2\n'
                   'position = 8.5\n')
    env = {**os.environ}
    env.setdefault("MUJOCO_GL", "egl")
    r = subprocess.run([sys.executable, "-m", "hoist_mj.cli", "render", "--config", str(cfg), "--out", str(out),
                        "--fps", "10", "--controller", "none", "--width", "64", "--height", "48"],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    from PIL import Image

    with Image.open(out) as img:
        assert img.n_frames >= 2 and img.size == (64, 48)
