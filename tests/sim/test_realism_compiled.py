"""The realistic hardware on the compiled engine: the damper lag and the sensor chain held to the Python engine.

Each realism option alone and composed, on both plants, with a law that does
not read the acceleration (fuzzy skyhook) and one that does (PID): every
recorded signal within 1e-9 of its largest magnitude (the issue's bound), and
on the prototype equal to the last bit (the same MuJoCo calls with the same
inputs, and the chain's kernels repeat the Python models' operations in the
same order; seeded noise is drawn from the same generator in the same blocks).
On the analytic model the plant's products are loops where numpy calls BLAS:
round-off (~1e-13 measured) that the closed loop carries along.

The kernels are also held to their Python models one tick at a time, on inputs
no run would produce (steps up and down, NaN-free but rough signals).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import controllers
from controllers import Controller
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.model.damper_dynamics import DamperDynamicsParams, DamperLag
from hoist_mj.model.sensors import SensorParams, Sensors
from hoist_mj.sim import loop
from hoist_mj.sim.plants import make_plant

pytest.importorskip("numba")
from plants import assert_same_run  # noqa: E402

from hoist_kernels.parts import OBS_SIZE, observation_array  # noqa: E402

SHORT = {"scenario.duration": 1.5}  # through the fault (at ~0.6 s) and its aftermath

#: Each realism option alone, and composed (the realistic leaderboard's hardware).
OPTIONS = {
    "lag": (DamperDynamicsParams(time_constant_up=0.02, time_constant_down=0.035), None),
    "acc_noise_bias": (None, SensorParams(acc_noise=0.02, acc_bias=0.005, seed=4)),
    "stroke_noise": (None, SensorParams(stroke_noise=2e-5, seed=5)),
    "estimated_velocities": (None, SensorParams(velocities="estimated", highpass_hz=0.3, rate_lowpass_hz=80.0)),
    "sensors_realistic": (None, SensorParams.realistic(seed=7)),
    "lag_and_sensors": (DamperDynamicsParams.realistic(), SensorParams.realistic()),
}
_ALL = {"current", "acc", "v", "vr", "deflection", "rate"}
#: What each option changes between the plant and the damper, and what each law reads.
CHANGES = {"lag": {"current"}, "acc_noise_bias": {"acc"}, "stroke_noise": {"deflection"},
           "estimated_velocities": {"v", "vr", "rate"}, "sensors_realistic": _ALL - {"current"},
           "lag_and_sensors": _ALL}
READS = {"fuzzy_skyhook": {"v", "vr", "current"}, "pid": {"acc", "deflection", "rate", "current"}}


def realistic(config, damper=None, sensors=None):
    sc = config.scenario
    return config._replace(scenario=dataclasses.replace(sc, damper=damper or sc.damper, sensors=sensors or sc.sensors))


@pytest.fixture(scope="module")
def base():
    return with_overrides(default_config(), SHORT)


def both(config, plant, make, **kw):
    return (loop.run(config, make(), plant, engine="auto", **kw),
            loop.run(config, make(), plant, engine="python", **kw))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["prototype", "analytic"])
@pytest.mark.parametrize("name", ["fuzzy_skyhook", "pid"])
@pytest.mark.parametrize("option", OPTIONS)
def test_compiled_engine_equals_python_with_realistic_hardware(base, kind, name, option):
    config = realistic(base, *OPTIONS[option])
    plant = make_plant(config, kind)
    a, b = both(config, plant, lambda: controllers.make(name, config))
    assert_same_run(a, b)
    if kind == "prototype":
        for sig in b.signals:
            np.testing.assert_array_equal(a[sig], b[sig], err_msg=sig)
    # The option acts (the run differs from the ideal hardware's) exactly when it changes something
    # the law reads: noise on a channel the law never reads leaves the ideal run, to the bit.
    ideal = loop.run(base, name, make_plant(base, kind))
    acts = bool(CHANGES[option] & READS[name])
    assert np.array_equal(a["acc"], ideal["acc"]) != acts


@pytest.mark.parametrize("damper", ["none", "ideal_force"])
def test_realistic_sensors_with_other_actuators(base, damper):
    # The lag acts on MR dampers' currents only (the loop builds it for them alone); the sensors act on any law.
    config = realistic(base, *OPTIONS["lag_and_sensors"])
    plant = make_plant(config, "prototype")
    a, b = both(config, plant, lambda: controllers.make("active_skyhook", config), damper=damper)
    assert_same_run(a, b)
    for sig in b.signals:
        np.testing.assert_array_equal(a[sig], b[sig], err_msg=sig)


def test_realistic_runs_report_progress_and_are_deterministic(base):
    config = realistic(base, *OPTIONS["lag_and_sensors"])
    plant = make_plant(config, "prototype")
    calls_a, calls_b = [], []
    a = loop.run(config, "pid", plant, progress=lambda k, n: calls_a.append((k, n)))
    again = loop.run(config, "pid", plant)
    loop.run(config, "pid", plant, engine="python", progress=lambda k, n: calls_b.append((k, n)))
    assert a.meta["engine"] == "compiled" and calls_a == calls_b and calls_a[-1] == (1500, 1500)
    for sig in a.signals:
        np.testing.assert_array_equal(a[sig], again[sig])


def test_another_seed_gives_other_noise_on_both_engines(base):
    plant = make_plant(base, "analytic")
    runs = {}
    for seed in (0, 1):
        config = realistic(base, None, SensorParams.realistic(seed=seed))
        runs[seed] = both(config, plant, lambda config=config: controllers.make("pid", config))
    assert not np.array_equal(runs[0][0]["current"], runs[1][0]["current"])
    for a, b in runs.values():
        assert_same_run(a, b)


def test_a_lag_or_sensors_subclass_runs_on_the_python_engine(base, monkeypatch):
    import hoist_mj.sim.loop as loop

    class LouderSensors(Sensors):
        def observe(self, *args):
            m = super().observe(*args)
            return m._replace(acc=2.0 * m.acc)

    class SlowLag(DamperLag):
        def step(self, command):
            return 0.5 * super().step(command)

    config = realistic(base, *OPTIONS["lag_and_sensors"])
    plant = make_plant(config, "analytic")
    for name, cls in (("Sensors", LouderSensors), ("DamperLag", SlowLag)):
        with monkeypatch.context() as mp:
            mp.setattr(loop, name, cls)
            assert loop.run(config, "pid", plant).meta["engine"] == "python"
    assert loop.run(config, "pid", plant).meta["engine"] == "compiled"


# ----------------------------------------------------------- kernels, one tick at a time
def _rough_inputs(rng, n):
    """True observations: a random walk in every channel, with jumps, so the filters and the lag all act."""
    obs = np.cumsum(rng.normal(0.0, 0.02, (n, OBS_SIZE)), axis=0)
    obs[:, 0] = np.arange(n) * 1e-3
    obs[n // 3] += 0.5  # a jump in every channel
    return obs


@pytest.mark.parametrize("params", [SensorParams.realistic(seed=11), SensorParams(acc_noise=0.1, seed=2),
                                    SensorParams(velocities="estimated", stroke_noise=1e-4, acc_bias=-0.3)])
def test_sensor_kernel_is_observe_to_the_bit(params):
    n = 2500  # past the Python model's first noise block (1024 ticks)
    sensors = Sensors(params, 1e-3)
    step = sensors.kernel(n).stepper(OBS_SIZE)
    rng = np.random.default_rng(0)
    for row in _rough_inputs(rng, n + 1):
        v, vr, d, dr = row[2:6], row[6:10], row[10:14], row[14:18]
        m = sensors.observe(row[1], v, vr, d, dr)
        got = step(row)
        want = observation_array(type("O", (), {"t": row[0], "acc": m.acc, "v": m.v, "vr": m.vr,
                                                "deflection": m.deflection, "deflection_rate": m.deflection_rate}))
        np.testing.assert_array_equal(got, want)


def test_sensor_noise_table_is_what_observe_draws():
    sensors = Sensors(SensorParams(acc_noise=1.0, seed=9), 1e-3)
    table = sensors.noise_table(3000)
    assert table.shape[0] >= 3001 and table.shape[0] % 1024 == 0
    drawn = [sensors._next_noise() for _ in range(3001)]  # the Python model's own draws, in order
    np.testing.assert_array_equal(table[:3001], np.array(drawn))


@pytest.mark.parametrize("lag_params", [DamperDynamicsParams(0.02, 0.05), DamperDynamicsParams(0.0, 0.03),
                                        DamperDynamicsParams()])
def test_lag_kernel_is_step_to_the_bit(lag_params):
    lag = DamperLag(lag_params, 1e-3)
    step = lag.kernel().stepper(4)
    rng = np.random.default_rng(1)
    commands = np.where(rng.random((600, 4)) < 0.1, rng.random((600, 4)), 0.0)
    commands = np.maximum.accumulate(commands, axis=0) * (rng.random((600, 4)) < 0.8)  # on-off switching
    for c in commands:
        np.testing.assert_array_equal(step(c), lag.step(c))


def test_a_python_controller_with_realistic_hardware_runs_on_the_python_engine(base):
    class Half(Controller):
        name = "half"

        def __call__(self, obs):
            return np.full(4, 0.5)

    config = realistic(base, *OPTIONS["lag_and_sensors"])
    res = loop.run(config, Half(), make_plant(config, "analytic"))
    assert res.meta["engine"] == "python"
