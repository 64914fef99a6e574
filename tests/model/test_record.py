"""The record format (docs/record.md): written and read back, and made from a run through the sensor chain."""

import dataclasses
import math

import numpy as np
import pytest

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.model.record import (
    COLUMNS,
    MIN_RATE_HZ,
    Record,
    read_record,
    record_from_run,
    record_text,
    write_record,
)
from hoist_mj.model.sensors import SensorParams, Sensors
from hoist_mj.sim import loop


def _config(duration=2.0, **sensors):
    data = {"scenario": {"speed": 9.0, "duration": duration},
            "faults": [{"kind": "step", "side": "A", "position": 8.0, "height": 0.01}]}
    if sensors:
        data["sensors"] = sensors
    return config_from_dict(data)


@pytest.fixture(scope="module")
def realistic_run():
    s = SensorParams.realistic(seed=3)
    cfg = _config(**{k: getattr(s, k) for k in ("acc_noise", "acc_bias", "stroke_noise", "seed", "velocities")})
    return cfg, loop.run(cfg, "skyhook", plant_kind="analytic")


def test_written_record_reads_back_to_its_printed_precision(tmp_path, realistic_run):
    cfg, res = realistic_run
    rec = record_from_run(res, cfg)
    path = write_record(tmp_path / "r.csv", rec)
    back = read_record(path)
    assert back.n == rec.n and back.has_strokes and back.has_currents
    np.testing.assert_allclose(back.time, rec.time, atol=1e-9)
    np.testing.assert_allclose(back.position, rec.position, atol=1e-6)
    np.testing.assert_allclose(back.acc_top, rec.acc_top, rtol=1e-5, atol=1e-9)  # 6 significant digits
    np.testing.assert_allclose(back.strokes, rec.strokes, atol=0.6e-7)  # written to 0.1 um
    np.testing.assert_allclose(back.currents, rec.currents, rtol=1e-4, atol=1e-9)
    assert record_text(back).splitlines()[0] == ",".join(COLUMNS)


def test_the_record_is_what_the_controllers_sensors_read(realistic_run):
    """Independent of record_from_run's own arithmetic: the project's Sensors object, fed the run's true
    signals tick by tick, gives the same strokes, and its velocity estimates imply the same shoe
    accelerometer readings (V_k = alpha V_(k-1) + g a_meas, inverted for a_meas)."""
    cfg, res = realistic_run
    rec = record_from_run(res, cfg)
    sensors = Sensors(cfg.scenario.sensors, cfg.scenario.control_period)
    sensors.reset()
    v_hat, strokes = [], []
    for k in range(len(res.t)):
        m = sensors.observe(res["acc"][k], res["container_v_at_shoe"][k],
                            res["container_v_at_shoe"][k] - res["shoe_v"][k], res["deflection"][k],
                            res["deflection_rate"][k])
        v_hat.append(m.v)
        strokes.append(m.deflection)
    v_hat, strokes = np.array(v_hat), np.array(strokes)
    np.testing.assert_allclose(rec.strokes, strokes, rtol=0, atol=1e-15)
    alpha, g = sensors._alpha, sensors._g
    a_meas = (v_hat[1:] - alpha * v_hat[:-1]) / g
    # The integrator starts on the second tick (the first has no previous sample).
    np.testing.assert_allclose(rec.acc_bottom[2:], a_meas[1:, 0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rec.acc_top[2:], a_meas[1:, 2], rtol=1e-9, atol=1e-9)
    assert rec.currents is not None and np.array_equal(rec.currents, res["current"])


def test_ideal_sensors_give_the_true_strokes_and_the_period_mean_acceleration():
    cfg = _config()
    res = loop.run(cfg, "none", plant_kind="analytic")
    rec = record_from_run(res, cfg)
    assert np.array_equal(rec.strokes, res["deflection"])
    dt = cfg.scenario.control_period
    np.testing.assert_allclose(rec.acc_top[1:], np.diff(res["container_v_at_shoe"][:, 2]) / dt, rtol=0, atol=1e-12)
    assert rec.currents is None  # no damper fitted: no current columns


def test_simulate_writes_a_record(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scenario]\nduration = 2.0\n")
    out = tmp_path / "o"
    assert main(["simulate", "--plant", "analytic", "--controller", "passive_on", "--config", str(cfg),
                 "--out", str(out), "--record", str(tmp_path / "trip.csv")]) == 0
    rec = read_record(tmp_path / "trip.csv")
    assert rec.rate_hz == pytest.approx(1000.0) and rec.has_strokes and rec.has_currents
    assert np.all(rec.currents == 1.0)


def test_record_checks_its_own_arrays():
    t = np.arange(10) * 1e-3
    with pytest.raises(ValueError, match="strokes"):
        Record(time=t, acc_top=t, acc_bottom=t, strokes=np.zeros((10, 3)))
    rec = Record(time=t, acc_top=t, acc_bottom=t, strokes=np.zeros((10, 4)))
    assert rec.without("strokes").strokes is None
    assert math.isclose(rec.rate_hz, 1000.0)
    assert dataclasses.replace(rec, source="x").source == "x"
    assert MIN_RATE_HZ == 200.0
