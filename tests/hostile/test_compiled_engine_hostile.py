"""The compiled engine under hostile conditions: its C library out of reach, the flags' address unknown,
Ctrl-C in a long run, a law that raises, parts described wrongly.  Each gets an asserted outcome."""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest

import controllers
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import loop
from hoist_mj.sim.plants import make_plant

pytest.importorskip("numba")

SHORT = {"scenario.duration": 0.6}


@pytest.fixture(scope="module")
def config():
    return with_overrides(default_config(), SHORT)


def test_without_mujocos_c_library_the_prototype_runs_on_the_python_engine(config, monkeypatch):
    from hoist_mj.sim import mujoco_api

    monkeypatch.setattr(mujoco_api, "step_functions", lambda: None)
    plant = make_plant(config, "prototype")
    assert plant.compiled() is None
    res = loop.run(config, "fuzzy_skyhook", plant)
    assert res.meta["engine"] == "python"


def test_a_library_of_another_version_is_not_used(monkeypatch):
    import mujoco

    from hoist_mj.sim import mujoco_api

    mujoco_api.step_functions.cache_clear()
    monkeypatch.setattr(mujoco, "mj_version", lambda: -1)
    try:
        assert mujoco_api.step_functions() is None
    finally:
        monkeypatch.undo()
        mujoco_api.step_functions.cache_clear()
    assert mujoco_api.step_functions() is not None


@pytest.mark.slow
def test_without_the_flags_address_the_substeps_keep_their_sensors_and_the_run_is_the_same(config, monkeypatch):
    from hoist_mj.sim import mujoco_api

    plant = make_plant(config, "prototype")
    assert mujoco_api.disableflags_address(plant.model) != 0  # found on this build
    fast = loop.run(config, "pid", plant)
    monkeypatch.setattr(mujoco_api, "disableflags_address", lambda model: 0)
    slow = loop.run(config, "pid", plant)
    assert slow.meta["engine"] == "compiled"
    for sig in fast.signals:
        np.testing.assert_array_equal(fast[sig], slow[sig])


def test_the_flags_probe_leaves_the_flags_as_found():
    from hoist_mj.sim import mujoco_api

    plant = make_plant(default_config(), "prototype")
    plant.model.opt.disableflags = 5
    address = mujoco_api.disableflags_address(plant.model)
    assert plant.model.opt.disableflags == 5 and address != 0
    import ctypes

    assert ctypes.c_int32.from_address(address).value == 5


def test_ctrl_c_stops_a_long_compiled_run_between_chunks_and_the_model_is_left_usable():
    config = with_overrides(default_config(), {"scenario.duration": 60.0})
    plant = make_plant(config, "prototype")
    flags = plant.model.opt.disableflags
    # Ctrl-C at its default, as a session started from a terminal has it (a background job, this suite run
    # with nohup, ignores it), and the kernels loaded first: a Ctrl-C landing while numba loads them is
    # raised inside llvmlite's destructors and swallowed, which only a ctrl_c_noted block (the command
    # line's) catches (tests/hostile/test_survey_sweep_interrupts_hostile.py).
    loop.run(with_overrides(default_config(), SHORT), "skyhook", make_plant(with_overrides(default_config(), SHORT),
                                                                          "prototype"))
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            loop.run(config, "skyhook", plant)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, inherited)
    # Stopped inside the run (the compiled loop returns every 1000 ticks), not after it:
    # a finished run leaves the plant at its last tick.
    assert plant.k != config.scenario.n_ticks
    assert plant.model.opt.disableflags == flags  # the substeps' sensor flag was restored
    short = with_overrides(default_config(), SHORT)
    again = make_plant(short, "prototype")
    a, b = loop.run(short, "skyhook", again), loop.run(short, "skyhook", again, engine="python")
    for sig in b.signals:
        np.testing.assert_array_equal(a[sig], b[sig])


@pytest.mark.slow
def test_a_progress_callback_that_raises_stops_the_run(config):
    plant = make_plant(config, "prototype")

    def stop(k, n):
        if k >= 200:
            raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        loop.run(config, "fuzzy_skyhook", plant, progress=stop)
    assert plant.k != config.scenario.n_ticks


def test_a_kernel_that_divides_by_zero_raises_as_its_python_law_does(config):
    # numba's division checks (error_model="python") raise ZeroDivisionError through the indirect calls.
    from hoist_kernels.parts import OBS_T, LawKernel, law_kernel

    @law_kernel
    def breaks_at(obs, params, state, command):
        for i in range(4):
            command[i] = 0.5
        if obs[OBS_T] >= params[0]:
            command[0] = 1.0 / (obs[OBS_T] - obs[OBS_T])
        return 0

    class Breaks(controllers.Controller):
        name = "breaks"

        def __call__(self, obs):
            if obs.t >= 0.2:
                return np.array([1.0 / (obs.t - obs.t), 0.5, 0.5, 0.5])
            return np.full(4, 0.5)

        def kernel(self):
            return LawKernel(breaks_at, params=np.array([0.2]), state=np.zeros(0))

    for kind in ("prototype", "analytic"):
        plant = make_plant(config, kind)
        for engine in ("auto", "python"):
            with pytest.raises(ZeroDivisionError):
                loop.run(config, Breaks(), plant, engine=engine)
        flags = plant.model.opt.disableflags if kind == "prototype" else None
        if flags is not None:
            assert loop.run(config, "none", plant).meta["engine"] == "compiled"


@pytest.mark.parametrize("bad", [np.zeros((2, 2)), "gains", {"kp": 1.0}])
def test_a_law_description_with_2d_or_text_params_is_refused_naming_the_field(bad):
    from controllers.kernels.skyhook import skyhook
    from hoist_kernels.parts import LawKernel

    with pytest.raises(ValueError, match=r"^LawKernel\.params (has shape|= .* is invalid: allowed a 1-D array)"):
        LawKernel(skyhook, params=bad, state=np.zeros(0))


def test_a_python_function_as_a_kernel_is_refused():
    from hoist_kernels.parts import LawKernel

    def not_compiled(obs, params, state, command):
        return 0

    with pytest.raises(TypeError, match="not a numba function compiled for the kernel signature"):
        LawKernel(not_compiled, params=np.zeros(1), state=np.zeros(0))


def test_a_sensor_table_shorter_than_the_run_gives_nan_not_other_ticks_noise():
    from hoist_mj.model.sensors import SensorParams, Sensors

    sensors = Sensors(SensorParams(acc_noise=0.1), 1e-3)
    spec = sensors.kernel(0)  # one block: 1024 ticks
    step = spec.stepper(18)
    obs = np.zeros(18)
    for _ in range(1024):
        assert np.isfinite(step(obs)).all()
    assert np.isnan(step(obs)).all()
