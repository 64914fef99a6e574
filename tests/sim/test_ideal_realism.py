"""The damper lag and the sensors at their ideal defaults change nothing: a loop built with them
records exactly what ``cosim.run`` records (bit for bit), so the paper's numbers reproduce.

The loop here is the plants' own recording loop (``plant.record_run``) with
the sensors between plant and controller and the lag between controller and
damper model, the way the control loop is to compose them.
"""

from __future__ import annotations

import numpy as np
import pytest

import controllers
from controllers import Observation
from hoist_mj.model import mr_damper
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.model.damper_dynamics import DamperDynamicsParams, DamperLag
from hoist_mj.model.sensors import SensorParams, Sensors
from hoist_mj.sim import loop
from hoist_mj.sim.plant import record_run
from hoist_mj.sim.plants import make_plant


def composed_run(config, name, lag_params, sensor_params):
    period = config.scenario.control_period
    ctrl, lag, sensors = controllers.make(name, config), DamperLag(lag_params, period), Sensors(sensor_params, period)
    plant = make_plant(config, "analytic")
    currents = []

    def forces_for(k, r):
        m = sensors.observe(r.acc, r.container_v_at_shoe, r.container_v_at_shoe - r.shoe_v, r.deflection,
                            r.deflection_rate)
        cmd = ctrl(Observation(r.t, m.acc, m.v, m.vr, m.deflection, m.deflection_rate))
        cur = lag.step(cmd)
        currents.append(cur)
        d, dr, c = r.deflection.tolist(), r.deflection_rate.tolist(), cur.tolist()
        return np.array([mr_damper.force_scalar(d[i], dr[i], c[i]) for i in range(4)])

    return record_run(plant, config, forces_for), np.array(currents)


@pytest.mark.parametrize("name, duration", [pytest.param("skyhook", None, marks=pytest.mark.slow),
                                            pytest.param("clipped_optimal", None, marks=pytest.mark.slow),
                                            ("skyhook", 2.5)])  # the quick lane's: past the step (1.38 s)
def test_ideal_lag_and_sensors_reproduce_the_loop_bit_for_bit(name, duration):
    config = default_config() if duration is None else with_overrides(default_config(),
                                                                       {"scenario.duration": duration})
    rec, cur = composed_run(config, name, DamperDynamicsParams(), SensorParams())
    # The Python engine: the compiled one is held to it separately (tests/sim/test_compiled_loop.py, 1e-9).
    ref = loop.run(config, name, plant_kind="analytic", engine="python")
    np.testing.assert_array_equal(rec["acc"], ref["acc"])
    np.testing.assert_array_equal(rec["damper_force"], ref["damper_force"])
    np.testing.assert_array_equal(cur, ref["current"])


@pytest.mark.slow
def test_realistic_settings_change_the_run():
    # The other side of the coin: the realistic presets are not a no-op.
    config = default_config()
    ideal, _ = composed_run(config, "skyhook", DamperDynamicsParams(), SensorParams())
    lagged, cur = composed_run(config, "skyhook", DamperDynamicsParams.realistic(), SensorParams.realistic())
    assert not np.array_equal(ideal["acc"], lagged["acc"])
    # The effective current is continuous with slope |c - y|/τ <= 1/τ A/s, so the
    # means of neighbouring periods (centres T apart) differ by at most T/τ = 0.05 A,
    # where the on-off law itself jumps by 1 A.
    assert np.max(np.abs(np.diff(cur, axis=0))) <= 0.05 + 1e-12
    assert np.max(np.abs(np.diff(composed_run(config, "skyhook", DamperDynamicsParams(), SensorParams())[1],
                                 axis=0))) == 1.0


def _realistic_config():
    lag, sens = DamperDynamicsParams.realistic(), SensorParams.realistic(seed=3)
    over = {f"damper.{k}": getattr(lag, k) for k in ("time_constant_up", "time_constant_down")}
    over.update({f"sensors.{k}": getattr(sens, k) for k in ("acc_noise", "acc_bias", "stroke_noise", "seed",
                                                             "velocities", "highpass_hz", "rate_lowpass_hz")})
    return with_overrides(default_config(), over), lag, sens


@pytest.mark.slow
@pytest.mark.parametrize("name", ["skyhook", "fuzzy_skyhook", "pid"])
def test_the_loop_applies_the_configs_damper_lag_and_sensors_as_composed_by_hand(name):
    # [damper] and [sensors] in the config put the same lag and sensor chain in cosim.run as
    # the hand composition above: the same arithmetic in the same order, so bit for bit (the
    # Python engine; the compiled one is held to it in tests/sim/test_realism_compiled.py).
    config, lag, sens = _realistic_config()
    rec, cur = composed_run(config, name, lag, sens)
    res = loop.run(config, name, plant_kind="analytic", engine="python")
    np.testing.assert_array_equal(res["acc"], rec["acc"])
    np.testing.assert_array_equal(res["damper_force"], rec["damper_force"])
    assert not np.array_equal(res["acc"], loop.run(default_config(), name, plant_kind="analytic")["acc"])
