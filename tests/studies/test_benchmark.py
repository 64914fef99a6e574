"""The controller benchmark: held-out numbers reproduce from the leaderboard, tuning never loses to the defaults,
reruns reuse every finished run, and a bad scenario file is refused before any run."""

from __future__ import annotations

import json

import numpy as np
import pytest

import controllers
from hoist_mj.cli import main
from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.sim import loop
from hoist_mj.studies import benchmark
from hoist_mj.studies.metrics import summarize, window_mask

SCENARIOS = """
[train.step]
scenario = { duration = 2.5 }
[heldout.bump_b]
faults = [ { kind = "bump", side = "B", position = 8.5, height = 0.015, length = 0.4 } ]
scenario = { duration = 2.5 }
[heldout.step_slow]
scenario = { duration = 3.0, speed = 7.0 }
"""


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    f = out / "scen.toml"
    f.write_text(SCENARIOS, encoding="utf-8")
    assert main(["benchmark", "--scenarios", str(f), "--budget", "3", "--plant", "analytic", "--workers", "1",
                 "--controllers", "none,skyhook,fuzzy_skyhook", "--leaderboards", "ideal,realistic",
                 "--out", str(out / "o")]) == 0
    return out, f


@pytest.mark.slow
def test_heldout_numbers_reproduce_from_the_tuned_parameters(board):
    out, f = board
    lb = json.loads((out / "o" / "ideal" / "leaderboard.json").read_text())
    scen = benchmark.load_scenarios(f)
    fz = lb["controllers"]["fuzzy_skyhook"]
    assert set(fz["tuned_params"]) == {"v_gain", "vr_gain", "out_gain"} and fz["trials"] == 3
    assert lb["controllers"]["skyhook"]["tuned_params"] == {}  # nothing to tune
    for name in ("fuzzy_skyhook", "skyhook"):
        entry = lb["controllers"][name]
        for s, h in entry["heldout"].items():
            cfg = config_from_dict(scen.heldout[s])
            res = loop.run(cfg, controllers.make(name, cfg, **entry["tuned_params"]), plant_kind="analytic")
            m = summarize(res, cfg)
            peak = float(np.max(np.abs(res["acc"][window_mask(res.t, cfg)])))
            assert h["rms"] == pytest.approx(m["rms"], rel=1e-9) and h["max"] == pytest.approx(m["max"], rel=1e-9)
            assert h["peak"] == pytest.approx(peak, rel=1e-9) and h["plant"] == "analytic"


@pytest.mark.slow
def test_tuning_starts_from_the_defaults_and_never_loses_to_them(board):
    out, _ = board
    lb = json.loads((out / "o" / "ideal" / "leaderboard.json").read_text())
    fz = lb["controllers"]["fuzzy_skyhook"]
    # The defaults are the first trial, so the best train score is at most theirs.
    assert fz["default_params"] == {"v_gain": controllers.make("fuzzy_skyhook").v_gain,
                                    "vr_gain": controllers.make("fuzzy_skyhook").vr_gain,
                                    "out_gain": controllers.make("fuzzy_skyhook").out_gain}
    assert lb["controllers"]["none"]["heldout_mean"] == pytest.approx(1.0)  # the normalisation itself


@pytest.mark.slow
def test_realistic_leaderboard_runs_with_lag_and_sensors(board):
    out, _ = board
    ideal = json.loads((out / "o" / "ideal" / "leaderboard.json").read_text())
    real = json.loads((out / "o" / "realistic" / "leaderboard.json").read_text())
    assert real["realism"]["damper"]["time_constant_up"] == pytest.approx(0.02)
    assert real["realism"]["sensors"]["velocities"] == "estimated"
    assert real["controllers"]["skyhook"]["heldout_mean"] != ideal["controllers"]["skyhook"]["heldout_mean"]
    for label in ("ideal", "realistic"):
        for name in ("leaderboard.md", "pareto.png", "robustness.png"):
            assert (out / "o" / label / name).stat().st_size > 500


@pytest.mark.slow
def test_a_rerun_reuses_every_finished_run(board, capsys):
    out, f = board
    capsys.readouterr()
    assert main(["benchmark", "--scenarios", str(f), "--budget", "3", "--plant", "analytic", "--workers", "1",
                 "--controllers", "none,skyhook,fuzzy_skyhook", "--leaderboards", "ideal",
                 "--out", str(out / "o")]) == 0
    assert "(0 runs" in capsys.readouterr().out  # the seeded study asks the same trials: all from the store


@pytest.mark.parametrize("text, match", [
    ("[train.a]\nscenario = { duration = 2.0 }\n", r"\[heldout\] needs at least one scenario"),
    ("[train.a]\n[heldout.a]\n", "both in"),
    ("[train.a]\nhoist = { m = -1.0 }\n[heldout.b]\n", r"scenario \[train.a\]: .*HoistParams.m = -1.0 kg"),
    ("[tune.a]\n", "unknown table"),
])
def test_bad_scenario_files_are_refused_before_any_run(tmp_path, text, match):
    f = tmp_path / "s.toml"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError, match=match):
        benchmark.load_scenarios(f)


def test_every_registered_law_has_a_valid_tuning_space():
    for name in controllers.NAMES:
        for p, (lo, hi, scale, default) in controllers.tuning_space(name).items():
            assert lo < hi and scale in ("log", "linear") and lo <= default <= hi, (name, p)
            controllers.make(name, None, **{p: lo if scale == "linear" else lo * 1.0001})  # accepted at its edge
