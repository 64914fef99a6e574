"""One-at-a-time sensitivity (the paper's Fig 8) on the prototype."""

import argparse
import json
import math

import pytest
from plants import ONE_ROW_FIT, one_row_config  # written for the one-row plant (tests/plants.py)

from hoist_mj.cli import sensitivity_cmd
from hoist_mj.errors import OutputError
from hoist_mj.model.config_io import with_overrides
from hoist_mj.studies import sensitivity, sweep

# 3 s covers the last shoe's passage at half the default speed (4.5 m/s: 2.8 s),
# which summarize() needs; three factors keep the prototype runs few (19).
SHORT = with_overrides(one_row_config(), {"scenario.duration": 3.0})
FACTORS = (0.5, 1.0, 1.5)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("sens")
    res = sensitivity.run_sensitivity(SHORT, out, factors=FACTORS, spec=sweep.ExecutorSpec(workers=2),
                                      show_progress=False)
    return out, res


@pytest.mark.slow
def test_json_has_every_parameter_in_si_units(study):
    out, _ = study
    data = json.loads((out / "sensitivity.json").read_text())
    assert set(data) == {"m", "J", "m_r", "k_r", "c_r", "k_s", "c_s", "step_height", "speed"}
    for name, entry in data.items():
        assert len(entry["values"]) == len(entry["impact_peak"]) == len(FACTORS)
        # The middle value is the default of the config, in the parameter object's SI unit.
        assert entry["values"][1] == sensitivity.default_value(SHORT, name)
        assert all(p is not None and p > 0 for p in entry["impact_peak"])
    assert data["m"]["values"] == [5000.0, 10000.0, 15000.0]
    assert data["speed"]["values"] == [4.5, 9.0, 13.5]
    # The default case ran once and is shared by every parameter.
    peaks_at_default = {e["impact_peak"][1] for e in data.values()}
    assert len(peaks_at_default) == 1


@pytest.mark.slow
def test_heavier_container_lowers_the_impact_peak(study):
    _, res = study
    pk = res.table["m"]["impact_peak"]
    assert pk[0] > pk[1] > pk[2]
    assert res.table["m"]["elasticity"] < 0
    assert res.comparison[0]["agree"] is True


@pytest.mark.slow
def test_a_higher_step_raises_the_impact_peak(study):
    _, res = study
    pk = res.table["step_height"]["impact_peak"]
    assert pk[0] < pk[1] < pk[2]


@pytest.mark.slow
def test_elasticity_is_the_log_slope_across_the_default(study):
    _, res = study
    e = res.table["k_r"]
    want = math.log(e["impact_peak"][2] / e["impact_peak"][0]) / math.log(e["values"][2] / e["values"][0])
    assert e["elasticity"] == pytest.approx(want, rel=1e-12)


@pytest.mark.slow
def test_peaks_equal_the_sweep_records(study):
    out, res = study
    rows = sweep.read_results(out / "results.csv")
    by_m = {r["hoist.m"]: float(r["impact_peak"]) for r in rows if r["hoist.m"]}
    assert by_m[repr(5000.0)] == res.table["m"]["impact_peak"][0]


@pytest.mark.slow
def test_comparison_names_every_finding_with_numbers(study):
    _, res = study
    assert [c["finding"] for c in res.comparison] == list(sensitivity.PAPER_FINDINGS)
    text = sensitivity_cmd.format_comparison(res.comparison)
    assert f"{res.table['m']['elasticity']:+.3f}" in text
    assert all(c["agree"] in (True, False, "partly") for c in res.comparison)


@pytest.mark.slow
def test_comparison_is_a_pure_function_of_the_saved_table(study):
    out, res = study
    doc = json.loads((out / "sensitivity_summary.json").read_text())
    # The saved table and context alone give the same findings, word for word.
    assert sensitivity.compare_with_paper(doc["parameters"], doc["context"]) == res.comparison
    assert doc["peak_mechanism"] == sensitivity.peak_mechanism(res.context)
    # No state between calls: a reason reads the same whatever was asked before it.
    first = {n: sensitivity.reason(n, res.context) for n in res.table}
    assert {n: sensitivity.reason(n, res.context) for n in reversed(list(res.table))} == first
    assert sensitivity.compare_with_paper(res.table, res.context) == res.comparison
    # The verdicts do not depend on the order of the table's entries.
    shuffled = dict(reversed(list(res.table.items())))
    assert [c["agree"] for c in sensitivity.compare_with_paper(shuffled, res.context)] == \
        [c["agree"] for c in res.comparison]
    # The shoe mode's mechanism is said once, beside the findings, which point to it.
    assert "Hz shoe mode" in doc["peak_mechanism"]
    text = " ".join(c["text"] for c in res.comparison)
    assert "Hz shoe mode" not in text and "see what makes the peak" in text


@pytest.mark.slow
def test_figures_drawn_from_the_result(study, tmp_path):
    from hoist_mj.views.sensitivity_figures import write_figures

    _, res = study
    figures = write_figures(res.table, tmp_path)
    assert [f.name for f in figures] == ["fig08_sensitivity.png", "fig08_sensitivity_normalized.png"]
    assert all(f.stat().st_size > 10_000 for f in figures)


def test_elasticity_of_a_power_law_is_its_exponent():
    values = [0.5, 0.9, 1.0, 1.1, 2.0]
    assert sensitivity.elasticity(values, [v ** -1.5 for v in values], 1.0) == pytest.approx(-1.5, rel=1e-12)
    # A failed neighbour (None) is skipped: the next point out is used.
    assert sensitivity.elasticity(values, [1.0, None, 1.0, 1.0, 1.0], 1.0) == 0.0
    assert math.isnan(sensitivity.elasticity([1.0, 2.0], [1.0, 2.0], 1.0))


@pytest.mark.parametrize("factors, match", [
    ((0.5, 1.5), "containing 1.0"),
    ((1.0, 1.5), "below and one above"),
    ((0.0, 1.0, 1.5), "> 0"),
    ((0.5, 0.5, 1.0, 1.5), "repeated"),
])
def test_bad_factors_are_refused(factors, match):
    with pytest.raises(ValueError, match=match):
        sensitivity.make_cases(SHORT, factors=factors)


def test_unknown_parameter_is_refused_with_the_allowed_list():
    with pytest.raises(ValueError, match="allowed a non-empty subset of m, J, m_r"):
        sensitivity.make_cases(SHORT, parameters=["mass"])


def test_command_on_the_analytic_plant_prints_table_and_comparison(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    # The one-row plant (symmetric shoes), 3 s.
    cfg.write_text(ONE_ROW_FIT.read_text(encoding="utf-8").replace("duration = 8.0", "duration = 3.0"),
                   encoding="utf-8")
    p = argparse.ArgumentParser()
    p.add_argument("--config")
    p.add_argument("--out")
    p.add_argument("--json", action="store_true")
    sensitivity_cmd.add_sensitivity_arguments(p)
    args = p.parse_args(["--config", str(cfg), "--out", str(tmp_path / "o"), "--plant", "analytic",
                         "--parameters", "m,J", "--factors", "0.8,1,1.2", "--workers", "1"])
    assert sensitivity_cmd.cmd_sensitivity(args) == 0
    text = capsys.readouterr().out
    assert "Against the paper's findings" in text and "container mass" in text
    data = json.loads((tmp_path / "o" / "sensitivity.json").read_text())
    assert set(data) == {"m", "J"}
    # l_h1 = l_h2 decouples pitch from the lateral acceleration at the centre of
    # mass: in the linear model J cannot change the index at all.
    assert data["J"]["trend"] == "flat"


@pytest.mark.slow
def test_a_second_run_into_the_same_folder_is_refused_unless_resumed(tmp_path, capsys):
    p = argparse.ArgumentParser()
    p.add_argument("--config")
    p.add_argument("--out")
    p.add_argument("--json", action="store_true")
    sensitivity_cmd.add_sensitivity_arguments(p)
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scenario]\nduration = 3.0\n")
    argv = ["--config", str(cfg), "--out", str(tmp_path / "o"), "--plant", "analytic", "--parameters", "m",
            "--factors", "0.8,1,1.2", "--workers", "1", "--json"]
    assert sensitivity_cmd.cmd_sensitivity(p.parse_args(argv)) == 0
    first = json.loads(capsys.readouterr().out)
    with pytest.raises(OutputError, match=r"holds this sweep, finished \(3 of 3 cases\): rerun with --resume"):
        sensitivity_cmd.cmd_sensitivity(p.parse_args(argv))
    assert sensitivity_cmd.cmd_sensitivity(p.parse_args([*argv, "--resume"])) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["parameters"] == first["parameters"] and again["comparison"] == first["comparison"]
    summary = json.loads((tmp_path / "o" / "sweep.json").read_text())
    assert summary["study"] == "sensitivity" and summary["ran"] == 0 and summary["skipped"] == 3


def test_the_reasons_follow_the_measured_direction():
    # The prose must not explain a rise where the study measured a fall, or the reverse.
    from hoist_mj.studies.sensitivity.paper import reason

    ctx = {"l_h1_m": 3.31, "l_h2_m": 4.69}
    assert "lowers the peak slightly (E = -0.036)" in reason("m_r", ctx, -0.036)
    assert "raising the peak" in reason("m_r", ctx, +0.05)
    assert "adds more than the extra damping takes off" in reason("c_s", ctx, +0.036)
    assert "damps that overshoot more than its own force" in reason("c_s", ctx, -0.08)
