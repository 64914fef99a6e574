"""A survey that covers the whole guide (issue 21): faults under the rollers at t = 0 are valid input.

A measured profile or random irregularity starting at 0 m was refused ("allowed above the upper
rollers at t = 0").  Both plants now start at rest on the faces they stand on, from the same state.
"""

import numpy as np
import pytest

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict, load_config
from hoist_mj.sim import loop

SURVEY = """position_m,offset_m
0.0,0.0
2.0,0.0015
4.0,-0.001
4.5,0.002
6.0,0.0005
9.0,0.0
"""


@pytest.fixture
def from_zero(tmp_path):
    (tmp_path / "s.csv").write_text(SURVEY)
    (tmp_path / "c.toml").write_text('[scenario]\nduration = 1.0\n[[faults]]\nkind = "profile"\nfile = "s.csv"\n')
    return load_config(tmp_path / "c.toml")


def _runs(cfg):
    return {p: loop.run(cfg, "none", plant_kind=p) for p in ("analytic", "prototype")}


def test_a_survey_from_0_m_runs_and_both_plants_start_in_equilibrium(from_zero):
    """At 4.69 m the upper rollers stand on the survey (1.4 mm into them) at t = 0.  Both plants start from
    the same displaced state (container 0.37 mm off its rest, shoes 3 and 4 by 1.2 and 0.6 mm): the
    container's acceleration over the first 20 ms stays below 1 % of the run's largest (a start from the
    undisplaced rest rings at once: checked below), and the two plants agree there."""
    runs = _runs(from_zero)
    a, p = runs["analytic"], runs["prototype"]
    assert a["x_c"][0] == pytest.approx(p["x_c"][0], rel=1e-9) and abs(a["x_c"][0]) > 1e-4
    np.testing.assert_allclose(p["shoe_x"][0], a["shoe_x"][0], atol=1e-8)
    for res in (a, p):
        peak = np.max(np.abs(res["acc"]))
        assert peak > 0
        assert np.max(np.abs(res["acc"][:20])) < 0.01 * peak
    np.testing.assert_allclose(p["acc"][:200], a["acc"][:200], atol=0.02 * np.max(np.abs(a["acc"])))


def test_without_the_equilibrium_the_start_rings(from_zero):
    """The check above can fail: the analytic plant started from the undisplaced rest on the same faces
    accelerates by tens of times more in its first 20 ms."""
    from hoist_mj.sim.analytic import AnalyticPlant
    from hoist_mj.sim.plant import open_loop

    plant = AnalyticPlant(from_zero)
    start = plant.x.copy()
    plant.reset = lambda: (AnalyticPlant.reset(plant), setattr(plant, "x", np.zeros_like(start)))[0]
    rung = open_loop(plant, from_zero)
    calm = _runs(from_zero)["analytic"]
    assert np.max(np.abs(rung["acc"][:20])) > 10 * np.max(np.abs(calm["acc"][:20]))


def test_random_irregularity_from_0_m_is_accepted_on_both_plants():
    cfg = config_from_dict({"scenario": {"duration": 1.0},
                            "faults": [{"kind": "random", "start": 0.0, "end": 30.0, "rms": 0.0005}]})
    runs = _runs(cfg)
    for res in runs.values():
        assert np.all(np.isfinite(res["acc"]))


def test_a_fault_below_every_roller_is_refused_in_one_line():
    with pytest.raises(ParameterError) as exc:
        config_from_dict({"faults": [{"kind": "bump", "position": -6.0}]})
    msg = str(exc.value)
    assert "\n" not in msg
    assert "faults[0] (bump): Bump.position puts the fault from -6.0 to -5.5 m, below the lower rollers" in msg
    assert "allowed a fault that reaches above -3.46 m" in msg
