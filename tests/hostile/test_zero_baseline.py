"""No fault energy (no fault, a 0-height step): reductions against a zero baseline are undefined (null, "n/a")
with a warning, validate checks that both models stay at rest, the benchmark refuses the scenario by name, and
the energy-runaway line stands on a scale the plant has without a fault."""

from __future__ import annotations

import json

import pytest
from hostile_inputs import NO_FAULT, ZERO_STEP

from hoist_mj.cli.main import main
from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import load_config
from hoist_mj.sim import loop
from hoist_mj.sim.events import lift_off_energy, runaway_reference
from hoist_mj.studies import sweep
from hoist_mj.studies.benchmark import load_scenarios


@pytest.mark.slow
@pytest.mark.parametrize("text", [NO_FAULT, ZERO_STEP])
def test_compare_reports_reductions_against_a_zero_baseline_as_undefined(tmp_path, toml, capsys, text):
    assert main(["compare", "--config", str(toml(text)), "--plant", "analytic", "--controllers", "none,passive_on",
                 "--out", str(tmp_path / "o")]) == 0
    out, err = capsys.readouterr()
    assert "n/a" in out and "e+" not in out and "reductions undefined" in err
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["controllers"]["passive_on"]["rms_reduction_pct"] is None
    assert any(w.startswith("reductions undefined") for w in summary["warnings"])


def test_no_false_energy_runaway_without_a_fault_on_the_prototype(toml):
    # The default's 4 kN preload on a 345 kN/m tyre: 23.2 J lifts a roller off; the faults inject 0.
    cfg = load_config(toml(ZERO_STEP))
    assert runaway_reference(cfg) == (pytest.approx(4000.0 ** 2 / (2 * 345000.0)), "lift-off")
    assert lift_off_energy(cfg) == pytest.approx(23.188, abs=1e-3)
    res = loop.run(cfg, "passive_on", plant_kind="prototype")
    events = res.meta["events"]
    assert events["energy_runaway"] is False and events["energy_reference"] == "lift-off"


@pytest.mark.slow
def test_validate_without_fault_energy_checks_both_models_stay_at_rest(tmp_path, toml, capsys):
    assert main(["validate", "--config", str(toml(NO_FAULT)), "--out", str(tmp_path / "o")]) == 0
    out, err = capsys.readouterr()
    assert "inf" not in out and "n/a" in out and "no fault energy" in err
    rep = json.loads((tmp_path / "o" / "validation.json").read_text())
    for key in ("displacement", "acceleration"):
        assert rep[key]["nrmse"] is None and rep[key]["at_rest"] is True and rep[key]["pass"] is True


def test_the_benchmark_refuses_a_scenario_without_fault_energy_by_name(toml):
    f = toml('[train.a]\nscenario = { duration = 2.5 }\n[heldout.flat]\nfault = { height = 0.0 }\n'
             'scenario = { duration = 2.5 }\n', "scen.toml")
    with pytest.raises(ParameterError, match=r"scen\.toml: scenario \[heldout\.flat\]: its faults inject no energy"):
        load_scenarios(f)


def test_sweep_reductions_against_a_zero_baseline_are_empty_cells(tmp_path, toml):
    cfg = load_config(toml(ZERO_STEP))
    cases = sweep.make_cases(cfg, {"scenario.speed": [9.0]}, ["none", "passive_on"], plant_kind="analytic")
    res = sweep.run_sweep(cases, tmp_path / "o", sweep.ExecutorSpec(workers=1), show_progress=False)
    assert all(v is None for r in res.reductions.values() for v in r.values())
    rows = sweep.read_results(tmp_path / "o" / "results.csv")
    assert [r["rms_reduction_pct"] for r in rows] == ["", ""]
