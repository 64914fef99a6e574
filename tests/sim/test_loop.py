"""The co-simulation loop on the analytic plant (the prototype has its own tests)."""

import numpy as np
import pytest

from controllers import Controller
from hoist_mj.errors import ControllerError
from hoist_mj.model import mr_damper
from hoist_mj.model.config_io import default_config, with_overrides
from hoist_mj.sim import loop
from hoist_mj.sim.analytic import simulate
from hoist_mj.sim.plants import make_plant

SHORT = {"scenario.duration": 2.0}


class Constant(Controller):
    name = "constant"

    def __init__(self, value, fitted=True):
        self.value = value
        self.actuator = "mr_damper" if fitted else "none"

    def __call__(self, obs):
        return self.value


def test_no_damper_loop_reproduces_the_direct_simulation():
    cfg = with_overrides(default_config(), SHORT)
    res = loop.run(cfg, Constant(np.zeros(4), fitted=False), plant_kind="analytic")
    ref = simulate(cfg)
    for name in ("x_c", "acc", "deflection", "roller_force"):
        np.testing.assert_array_equal(res[name], ref[name])
    assert np.all(res["damper_force"] == 0)


def test_damper_force_applied_is_the_tanh_model_at_the_measured_stroke():
    cfg = with_overrides(default_config(), SHORT)
    cur = np.array([0.0, 0.3, 0.7, 1.0])
    res = loop.run(cfg, Constant(cur), plant_kind="analytic")
    want = mr_damper.force(res["deflection"], res["deflection_rate"], np.broadcast_to(cur, res["deflection"].shape))
    np.testing.assert_allclose(res["damper_force"], want, rtol=1e-12, atol=1e-9)
    assert np.all(res["current"] == cur)


def test_a_fitted_damper_dissipates_energy_and_calms_the_container():
    cfg = with_overrides(default_config(), SHORT)
    off = loop.run(cfg, Constant(np.zeros(4), fitted=False), plant_kind="analytic")
    on = loop.run(cfg, Constant(np.ones(4)), plant_kind="analytic")
    power = (on["damper_force"] * on["deflection_rate"]).sum(axis=1)
    t = on.t
    assert np.trapezoid(power, t) > 0
    late = t > 1.5
    assert np.sqrt(np.mean(on["acc"][late] ** 2)) < np.sqrt(np.mean(off["acc"][late] ** 2))


@pytest.mark.parametrize("bad, match", [
    (np.array([0.1, 0.2, np.nan, 0.0]), "currents"),
    (np.array([0.1, 0.2, 0.3]), "shape"),
    (np.array([0.1, 0.2, 1.5, 0.0]), r"\[0.0, 1.0\] A"),
    ("abc", "returned"),
])
def test_bad_controller_output_stops_the_run_naming_controller_and_tick(bad, match):
    class Bad(Controller):
        name = "bad_one"

        def __call__(self, obs):
            return bad if obs.t >= 0.0105 else np.zeros(4)

    cfg = with_overrides(default_config(), SHORT)
    with pytest.raises(ControllerError, match=match) as exc:
        loop.run(cfg, Bad(), plant_kind="analytic")
    assert "'bad_one'" in str(exc.value) and "tick 11" in str(exc.value)


def test_unknown_plant_refused():
    with pytest.raises(ValueError, match="plant = 'adams'"):
        make_plant(default_config(), "adams")


def test_deterministic_and_round_trips(tmp_path):
    cfg = with_overrides(default_config(), SHORT)
    a = loop.run(cfg, Constant(np.full(4, 0.5)), plant_kind="analytic")
    b = loop.run(cfg, Constant(np.full(4, 0.5)), plant_kind="analytic")
    for k in a.signals:
        np.testing.assert_array_equal(a[k], b[k])
    path = a.save(tmp_path / "run.npz")
    back = type(a).load(path)
    for k in a.signals:
        np.testing.assert_array_equal(a[k], back[k])
    assert back.units["damper_force"] == "N" and back.meta["controller"] == "constant"


@pytest.mark.parametrize("kind", ["analytic", "prototype"])
def test_loop_and_direct_simulation_record_the_same_signals_under_damper_force(kind):
    """With forces applied, the loop and each model's own ``simulate`` (fed the
    same forces through its callback) record identical arrays, acceleration
    included: one convention (acceleration under the force just applied)."""
    from hoist_mj.sim import prototype

    cfg = with_overrides(default_config(), SHORT)
    cur = np.array([1.0, 0.4, 0.0, 0.8])
    looped = loop.run(cfg, Constant(cur), plant_kind=kind)
    direct_sim = simulate if kind == "analytic" else prototype.simulate
    direct = direct_sim(cfg, damper_forces=lambda r: mr_damper.force(r.deflection, r.deflection_rate, cur))
    assert np.abs(looped["damper_force"]).max() > 100  # the forces matter
    for name in ("x_c", "theta", "acc", "deflection", "deflection_rate", "damper_force", "roller_force"):
        # Same arithmetic in the same order except the damper force (scalar vs
        # vectorized formula: round-off, 1e-12 relative), which feeds back.  The
        # prototype's contact force is recorded under the force just applied, like
        # the acceleration (measured 3e-14 relative here).
        np.testing.assert_allclose(looped[name], direct[name], rtol=1e-9, atol=1e-9 * np.abs(direct[name]).max())
