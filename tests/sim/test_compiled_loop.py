"""The compiled engine of the control loop (``loop.run(engine="auto")``) held to the Python engine.

Every built-in controller, with default and non-default parameters, on both
plants: every recorded signal equal to 1e-9 of its largest magnitude (the
issue's bound).  On the prototype the compiled loop makes the same MuJoCo
calls with the same inputs, so it is measured equal to the last bit; on the
analytic model its matrix products are loops where numpy calls BLAS, so the
two differ by round-off (measured ~5e-13) that the closed loop carries along.
Failures (a law yielding NaN or an out-of-range command, a plant that
diverges) must stop both engines with the same message.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from plants import assert_same_run

import controllers
from controllers import Controller
from controllers.fuzzy_skyhook import FuzzySkyhook
from controllers.pid import PIDSemiActive
from controllers.skyhook import Skyhook
from hoist_mj.errors import ControllerError, ParameterError, SimulationError
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import loop
from hoist_mj.sim.actuation import IdealForce, MRDampers
from hoist_mj.sim.plants import make_plant

kernels = pytest.importorskip("controllers.kernels")

SHORT = {"scenario.duration": 1.5}  # through the fault (at ~0.6 s) and its aftermath


@pytest.fixture(scope="module")
def config():
    return with_overrides(default_config(), SHORT)


@pytest.fixture(scope="module")
def plants(config):
    return {kind: make_plant(config, kind) for kind in ("prototype", "analytic")}


def both(config, plant, make, **kw):
    return (loop.run(config, make(), plant, engine="auto", **kw),
            loop.run(config, make(), plant, engine="python", **kw))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["prototype", "analytic"])
@pytest.mark.parametrize("name", controllers.NAMES)
def test_compiled_engine_equals_python_for_every_builtin_controller(config, plants, kind, name):
    a, b = both(config, plants[kind], lambda: controllers.make(name, config))
    assert_same_run(a, b)
    if kind == "prototype":  # same MuJoCo calls with the same inputs
        for sig in b.signals:
            np.testing.assert_array_equal(a[sig], b[sig], err_msg=sig)


@pytest.mark.parametrize("period", [0.0005, 0.002])  # one physics step per tick; four
@pytest.mark.parametrize("name", ["fuzzy_skyhook", "pid"])  # without and with the acceleration read
def test_compiled_prototype_equals_python_at_other_control_periods(name, period):
    cfg = with_overrides(default_config(), {**SHORT, "scenario.control_period": period})
    plant = make_plant(cfg, "prototype")
    a, b = both(cfg, plant, lambda: controllers.make(name, cfg))
    assert a.meta["physics_substeps"] == round(period / 0.0005)
    for sig in b.signals:
        np.testing.assert_array_equal(a[sig], b[sig], err_msg=sig)


@pytest.mark.parametrize("example", ["bend", "multi_trapezoid"])  # a guide window; a hoisting cycle
def test_compiled_prototype_equals_python_on_curved_guides_and_hoisting_cycles(example):
    from pathlib import Path

    from hoist_mj.model.config_io import load_config

    path = Path(__file__).resolve().parents[2] / "examples" / "faults" / f"{example}.toml"
    cfg = with_overrides(load_config(path), {"scenario.duration": 2.0})
    plant = make_plant(cfg, "prototype")
    assert plant.guide_window is not None or plant._cycle is not None
    a, b = both(cfg, plant, lambda: controllers.make("fuzzy_skyhook", cfg))
    for sig in b.signals:
        np.testing.assert_array_equal(a[sig], b[sig], err_msg=sig)


NON_DEFAULT = {
    "fuzzy_unit_gains": lambda cfg: FuzzySkyhook(1.0, 1.0, 1.0),
    "fuzzy_other_gains": lambda cfg: FuzzySkyhook(3.0, 0.5, 1.2),
    "pid_kd_0": lambda cfg: PIDSemiActive(cfg, kd=0.0),
    "pid_ki_0_tight": lambda cfg: PIDSemiActive(cfg, kp=900.0, ki=0.0, kd=8.0),
    "pid_clamped": lambda cfg: PIDSemiActive(cfg, integral_limit=20.0),
    "constant_0.37": lambda cfg: controllers.ConstantCurrent(0.37),
}


@pytest.mark.parametrize("kind", ["prototype", "analytic"])
@pytest.mark.parametrize("case", NON_DEFAULT)
def test_compiled_engine_runs_the_parameters_the_controller_has(config, plants, kind, case):
    a, b = both(config, plants[kind], lambda: NON_DEFAULT[case](config))
    assert_same_run(a, b)


@pytest.mark.parametrize("kind", ["prototype", "analytic"])
@pytest.mark.parametrize("damper", ["none", "ideal_force"])
def test_compiled_engine_with_other_actuators(config, plants, kind, damper):
    # A law's commands read as forces (skyhook's 0/1 -> 0/1 N) or ignored (no damper).
    a, b = both(config, plants[kind], Skyhook, damper=damper)
    assert_same_run(a, b)
    assert a.meta["actuator"] == damper
    assert np.all(a["current"] == 0)


def test_python_controllers_and_overrides_run_in_python(config, plants):
    class Groundhook(Controller):  # the README's example: no kernel
        name = "groundhook"

        def __call__(self, obs):
            return np.where((obs.v - obs.vr) * obs.vr < 0, 1.0, 0.0)

    class HalfSkyhook(Skyhook):  # overrides the law: the inherited kernel must not stand in
        name = "half_skyhook"

        def __call__(self, obs):
            return 0.5 * super().__call__(obs)

    class SoftDampers(MRDampers):
        def forces(self, commands, deflection, deflection_rate):
            return 0.5 * super().forces(commands, deflection, deflection_rate)

    plant = plants["analytic"]
    assert loop.run(config, Groundhook(), plant).meta["engine"] == "python"
    half = loop.run(config, HalfSkyhook(), plant)
    assert half.meta["engine"] == "python" and half["current"].max() == 0.5
    assert loop.run(config, Skyhook(), plant, damper=SoftDampers()).meta["engine"] == "python"
    kept = []
    res = loop.run(config, Skyhook(), plant, observer=lambda k, p: kept.append(k))
    assert res.meta["engine"] == "python" and len(kept) == config.scenario.n_ticks + 1


def test_invalid_engine_refused(config):
    with pytest.raises(ParameterError, match=r"engine = 'numba' is invalid: allowed one of 'auto', 'python'"):
        loop.run(config, "skyhook", plant_kind="analytic", engine="numba")


@pytest.mark.parametrize("kind", ["prototype", "analytic"])
def test_compiled_runs_are_deterministic_and_report_progress(config, plants, kind):
    calls_a, calls_b = [], []
    a = loop.run(config, "fuzzy_skyhook", plants[kind], progress=lambda k, n: calls_a.append((k, n)))
    b = loop.run(config, "fuzzy_skyhook", plants[kind])
    for sig in a.signals:
        np.testing.assert_array_equal(a[sig], b[sig])
    loop.run(config, "fuzzy_skyhook", plants[kind], engine="python", progress=lambda k, n: calls_b.append((k, n)))
    assert calls_a == calls_b and calls_a[-1] == (1500, 1500)


# ------------------------------------------------------------------ failures
@kernels.law_kernel
def _bad_law(obs, params, state, command):
    """params = [t_bad (s), value]: 0.5 A before t_bad, then ``value`` on damper 3."""
    for i in range(4):
        command[i] = 0.5
    if obs[kernels.OBS_T] >= params[0]:
        command[2] = params[1]
    return 0


class _Bad(Controller):
    """The same bad law in Python and as a kernel."""

    name = "bad_one"

    def __init__(self, value, actuator="mr_damper"):
        self.value = value
        self.actuator = actuator

    def __call__(self, obs):
        out = np.full(4, 0.5)
        if obs.t >= 0.0105:
            out[2] = self.value
        return out

    def kernel(self):
        return kernels.LawKernel(_bad_law, params=np.array([0.0105, self.value]), state=np.zeros(0))


def _messages(config, plant, make, **kw):
    out = []
    for engine in ("auto", "python"):
        with pytest.raises((ControllerError, SimulationError)) as exc:
            loop.run(config, make(), plant, engine=engine, **kw)
        out.append((type(exc.value), str(exc.value)))
    return out


@pytest.mark.parametrize("kind", ["prototype", "analytic"])
@pytest.mark.parametrize("value, match", [(np.nan, r"currents \[0\.5, 0\.5, nan, 0\.5\] A"),
                                          (1.5, r"allowed finite values in \[0\.0, 1\.0\] A"),
                                          (-0.25, r"currents \[0\.5, 0\.5, -0\.25, 0\.5\] A")])
def test_bad_commands_stop_both_engines_with_the_same_message(config, plants, kind, value, match):
    flags = plants["prototype"].model.opt.disableflags
    (ta, ma), (tb, mb) = _messages(config, plants[kind], lambda: _Bad(value))
    assert ta is tb is ControllerError and ma == mb
    assert "'bad_one' at tick 11 (t = 0.0110 s)" in ma and re.search(match, ma)
    # The compiled prototype loop skips sensors inside a period: the model's flags are back.
    assert plants["prototype"].model.opt.disableflags == flags


@pytest.mark.parametrize("kind", ["prototype", "analytic"])
def test_out_of_range_force_stops_both_engines_with_the_same_message(config, plants, kind):
    (ta, ma), (tb, mb) = _messages(config, plants[kind], lambda: _Bad(2500.0, "ideal_force"))
    assert ta is tb is ControllerError and ma == mb and "[-2000, 2000] N" in ma


def test_a_prototype_out_of_bounds_stops_both_engines_with_the_same_message(config, plants):
    msgs = []
    match = r"Prototype with controller 'bad_one' failed at tick \d+ \(t = .* s\): prototype diverged at .* beyond"
    for engine in ("auto", "python"):
        with pytest.raises(SimulationError, match=match) as exc:
            loop.run(config, _Bad(1e7), plants["prototype"], engine=engine, damper=IdealForce(max_force=1e8))
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]


def test_a_prototype_mujoco_resets_stops_both_engines_with_the_same_message(config, tmp_path, monkeypatch):
    # A rim of 1e-12 kg: its contact is stiff beyond what the step resolves, so the
    # acceleration passes MuJoCo's 1e10 and MuJoCo warns (bad qacc) and resets the state.
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here
    msgs = []
    for engine in ("auto", "python"):
        plant = make_plant(config, "prototype")
        rim = plant.model.body("roller_1").id
        plant.model.body_mass[rim] = plant.model.body_inertia[rim] = 1e-12
        with pytest.raises(SimulationError, match=r"Prototype with controller 'skyhook' failed at tick \d+ "
                                                  r"\(t = .* s\): prototype diverged by t = .* s: "
                                                  r"MuJoCo mjWARN_BADQACC") as exc:
            loop.run(config, "skyhook", plant, engine=engine)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]


# The Python engine's numpy read-outs warn about the NaN on the way (the
# compiled engine does not); the error both end with is the point here.
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
@pytest.mark.parametrize("name", ["none", "skyhook"])
def test_a_diverging_analytic_model_stops_both_engines_with_the_same_message(config, name):
    # A linear model this stable cannot be driven to overflow by finite forces,
    # and where an overflow happens depends on the order of a sum; a NaN in the
    # guide excitation at tick 700 enters the state advanced to tick 700 (FOH), on both.
    plant = make_plant(config, "analytic")
    plant._W_all[700, 0] = np.nan
    msgs = []
    for engine in ("auto", "python"):
        with pytest.raises(SimulationError, match=rf"AnalyticPlant with controller '{name}' failed at tick \d+ "
                                                  r"\(t = .* s\): analytic model diverged at t = .* s "
                                                  r"\(non-finite state\)") as exc:
            loop.run(config, name, plant, engine=engine)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and "tick 700 (t = 0.7000 s)" in msgs[0]
