"""Benchmark: every input refused before any run (and before --out is made), named; the single-fault form
accepted; the ideal leaderboard ideal whatever --config says, and every board records its hardware."""

from __future__ import annotations

import json
import re

import pytest
from hostile_inputs import one_line_error

from hoist_mj.cli.main import main
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.sim import loop
from hoist_mj.studies import benchmark
from hoist_mj.studies.metrics import summarize

TRAIN = "[train.a]\nscenario = { duration = 2.5 }\n"


@pytest.fixture
def no_runs(monkeypatch):
    def forbidden(ev):
        raise AssertionError("a run started before every input was checked")
    monkeypatch.setattr(benchmark, "evaluate", forbidden)


def _bench(toml, tmp_path, scen: str, *extra: str) -> int:
    f = toml(scen, "scen.toml")
    return main(["benchmark", "--scenarios", str(f), "--budget", "1", "--plant", "analytic", "--workers", "1",
                 "--controllers", "none,pid", "--leaderboards", "ideal", "--out", str(tmp_path / "o"), *extra])


@pytest.mark.parametrize("extra, match", [
    (("--seed", "-3"), r"--seed -3 is invalid: allowed an integer from 0 to 4294967295"),
    (("--seed", str(2 ** 32)), r"--seed 4294967296 is invalid"),
])
def test_a_seed_the_tuner_cannot_take_is_refused_first(tmp_path, toml, capsys, no_runs, extra, match):
    assert _bench(toml, tmp_path, TRAIN + "[heldout.b]\nscenario = { duration = 2.5 }\n", *extra) == 2
    assert re.search(match, one_line_error(capsys))


def test_a_window_that_opens_too_late_is_named_before_any_run(tmp_path, toml, capsys, no_runs):
    assert _bench(toml, tmp_path, TRAIN + "[heldout.late]\nscenario = { duration = 1.0 }\n") == 2
    line = one_line_error(capsys)
    assert "scen.toml: scenario [heldout.late]: scenario.duration = 1.0 s is invalid" in line, line


def test_bad_workers_are_refused_before_the_output_folder_is_made(tmp_path, toml, capsys, no_runs):
    assert _bench(toml, tmp_path, TRAIN + "[heldout.b]\nscenario = { duration = 2.5 }\n", "--workers", "-1") == 2
    assert "workers = -1 is invalid" in one_line_error(capsys) and not (tmp_path / "o").exists()


def test_the_single_fault_form_is_one_fault(toml):
    f = toml(TRAIN + "[heldout.b]\nfault = { height = 0.01, side = \"B\" }\nscenario = { duration = 2.5 }\n")
    scen = benchmark.load_scenarios(f)
    (fault,) = config_from_dict(scen.heldout["b"]).faults
    assert (fault.kind, fault.side, fault.height) == ("step", "B", 0.01)


@pytest.mark.slow
def test_the_ideal_board_is_ideal_whatever_the_config_says_and_records_its_hardware(tmp_path, toml, capsys):
    noisy = toml('[sensors]\nacc_noise = 0.05\nvelocities = "estimated"\n[damper]\ntime_constant_up = 0.02\n')
    scen = toml(TRAIN + "[heldout.b]\nscenario = { duration = 2.5 }\n", "scen.toml")
    assert main(["benchmark", "--config", str(noisy), "--scenarios", str(scen), "--budget", "1", "--plant",
                 "analytic", "--workers", "1", "--controllers", "none,skyhook", "--leaderboards", "ideal,realistic",
                 "--out", str(tmp_path / "o")]) == 0
    assert "--config sets [damper] or [sensors]: each leaderboard replaces them" in capsys.readouterr().err
    for label in ("ideal", "realistic"):
        board = json.loads((tmp_path / "o" / label / "leaderboard.json").read_text())
        assert board["realism"] == benchmark.hardware(label)
        assert f"Hardware ({label}, applied over every scenario): [damper] time_constant_up" in (
            tmp_path / "o" / label / "leaderboard.md").read_text()
    ideal = json.loads((tmp_path / "o" / "ideal" / "leaderboard.json").read_text())
    # The right number: skyhook's held-out RMS is that of a run with ideal sensors and no lag.
    cfg = config_from_dict({"scenario": {"duration": 2.5}})
    assert ideal["controllers"]["skyhook"]["heldout"]["b"]["rms"] == summarize(
        loop.run(cfg, "skyhook", plant_kind="analytic"), cfg)["rms"]
    assert benchmark.hardware("ideal")["sensors"]["acc_noise"] == 0.0


def test_a_laws_tuner_seed_depends_on_the_seed_and_its_name_only():
    # Registering a law must not move another law's row: its tuner seed is no place in a list.
    from hoist_mj.studies.benchmark import tuner_seed

    seeds = {(s, n): tuner_seed(s, n) for s in (0, 1, 2 ** 32 - 1) for n in ("pid", "skyhook", "policy")}
    assert len(set(seeds.values())) == len(seeds)
    assert all(0 <= v < 2 ** 32 for v in seeds.values())
    assert tuner_seed(0, "pid") == seeds[(0, "pid")]  # a pure function
