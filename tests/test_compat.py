"""The compatibility modules users' scripts import (README "Layout"): each name is the real one, not a copy.

``hoist_mj.cosim``, ``hoist_mj.params`` and ``hoist_mj.metrics`` only re-export; every other test imports
the modules by their real path, so this file is the one place that holds these entry points working.
"""

import importlib
import math

import pytest

REAL_HOMES = {
    "hoist_mj.cosim": {"run": "hoist_mj.sim.loop", "make_plant": "hoist_mj.sim.plants",
                       "PLANTS": "hoist_mj.sim.plants"},
    "hoist_mj.params": {**{n: "hoist_mj.model.params" for n in ("Config", "GuideFault", "HoistParams", "Scenario")},
                        **{n: "hoist_mj.model.config_io" for n in (
                            "config_from_dict", "config_to_dict", "config_to_toml", "default_config", "load_config",
                            "read_toml", "save_config", "with_overrides")}},
    "hoist_mj.metrics": {n: "hoist_mj.studies.metrics" for n in (
        "acceleration_metrics", "impact", "impact_peak", "reductions", "summarize")},
}


@pytest.mark.parametrize("module", sorted(REAL_HOMES))
def test_a_compatibility_module_re_exports_exactly_its_names(module):
    mod = importlib.import_module(module)
    assert sorted(mod.__all__) == sorted(REAL_HOMES[module])
    for name, home in REAL_HOMES[module].items():
        assert getattr(mod, name) is getattr(importlib.import_module(home), name), f"{module}.{name}"


def test_the_readme_entry_points_run():
    # What README "Layout" promises scripts: cosim.run, params.default_config / load_config, metrics.summarize.
    from hoist_mj import cosim, metrics, params

    cfg = params.default_config()
    res = cosim.run(cfg, "none", plant_kind="analytic")
    assert res.meta["plant"] == "AnalyticPlant"
    m = metrics.summarize(res, cfg)
    assert math.isfinite(m["impact_peak"]) and m["impact_peak"] > 0.0  # the default fault is met
