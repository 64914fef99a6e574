"""export-model of a config with curved faults (issue 21): the file holds faces, and says until when.

The export of a bump, bend or random fault wrote the prototype's window boxes parked at z = -100 000 m:
the model had no face under its rollers, and stepped in plain MuJoCo the container drifted into guide A.
Now the file holds the window's boxes as placed at t = 0 (each lengthened while its roller's path stays
on it), the whole face as visual geoms, and a note with the time plain MuJoCo keeps the container on its
guides; these tests step the file in plain MuJoCo for that time.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hoist_mj.cli import main
from hoist_mj.model.config_io import load_config
from hoist_mj.sim.plant import open_loop
from hoist_mj.sim.prototype import Prototype
from hoist_mj.sim.prototype_model import exported_hold

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "faults"


def _step_plain(path: Path, seconds: float):
    """Step the file in plain MuJoCo from its rest keyframe for ``seconds``: per step, the container's
    lateral position and each roller's normal force (touch sensor)."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("rest").id)
    n = int(round(seconds / m.opt.timestep))
    adr = [int(m.sensor(f"roller_{i}_force").adr[0]) for i in (1, 2, 3, 4)]
    x_c, force = np.zeros(n), np.zeros((n, 4))
    for k in range(n):
        mujoco.mj_step(m, d)
        x_c[k] = d.qpos[m.joint("x_c").qposadr[0]]
        force[k] = d.sensordata[adr]
    return m, x_c, force


@pytest.mark.slow
@pytest.mark.parametrize("example", ["bump", "bend", "random", "multi_trapezoid"])
def test_exported_curved_guides_hold_the_container_for_the_time_they_promise(example, tmp_path):
    cfg = load_config(EXAMPLES / f"{example}.toml")
    out = tmp_path / f"{example}.xml"
    assert main(["export-model", "--config", str(EXAMPLES / f"{example}.toml"), "--out", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    hold = exported_hold(cfg)
    assert hold is not None and hold > 0.1
    assert f"until t = {hold:.4g} s" in text
    m, x_c, force = _step_plain(out, hold)
    plant = Prototype(cfg)
    clearance = plant._limit_x
    assert np.max(np.abs(x_c)) < 0.01 * clearance  # on its guides: no drift towards either
    assert np.all(force > 1000.0)  # every roller pressed on a face (preload 4 kN) at every step
    # Before a fault the exported file and the prototype are one plant: the same container motion (to
    # 0.1 um: the file's boxes run straight while the path departs from them by up to 10 um).
    sig = open_loop(plant, cfg)
    ticks = int(hold / cfg.scenario.control_period)
    steps = cfg.scenario.substeps
    np.testing.assert_allclose(x_c[steps - 1:ticks * steps:steps], sig["x_c"][1:ticks + 1], atol=1e-7)
    # The whole face is drawn, touching nothing.
    faces = [g for g in range(m.ngeom) if m.geom(g).name.startswith("guide_") and "_face_" in m.geom(g).name]
    assert faces and all(m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 for g in faces)


def test_a_face_under_the_rollers_at_t0_is_promised_for_less(tmp_path):
    """A survey from 0 m: the upper rollers stand on it, so the file holds only as long as the tick-0 box
    runs along their path; the promise says so and holds."""
    (tmp_path / "s.csv").write_text("position_m,offset_m\n0.0,0.0\n4.0,0.002\n4.8,0.002\n9.0,0.0\n")
    (tmp_path / "c.toml").write_text('[scenario]\nduration = 1.0\n[[faults]]\nkind = "profile"\nfile = "s.csv"\n')
    cfg = load_config(tmp_path / "c.toml")
    hold = exported_hold(cfg)
    assert 0.0 < hold < 0.02  # the survey turns 11 cm above the upper rollers' start
    out = tmp_path / "m.xml"
    assert main(["export-model", "--config", str(tmp_path / "c.toml"), "--out", str(out)]) == 0
    _, x_c, force = _step_plain(out, hold)
    assert np.all(force > 1000.0) and np.max(np.abs(x_c)) < 1e-3


def test_steps_and_gaps_export_as_fixed_boxes_for_the_whole_run(tmp_path):
    cfg_path = EXAMPLES / "gap.toml"
    assert exported_hold(load_config(cfg_path)) is None
    out = tmp_path / "gap.xml"
    assert main(["export-model", "--config", str(cfg_path), "--out", str(out)]) == 0
    assert "a window in the prototype" not in out.read_text(encoding="utf-8")
    _, x_c, force = _step_plain(out, 2.0)
    assert np.all(np.isfinite(x_c)) and np.max(np.abs(x_c)) < 0.01
