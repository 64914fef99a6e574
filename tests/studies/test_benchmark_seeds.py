"""The benchmark over several tuner seeds: --seeds parsing, the aggregate against hand-computed numbers, every
seed folder a single-seed folder, laws with nothing to tune identical under every seed, resume and Ctrl-C."""

from __future__ import annotations

import json
import math

import pytest

from hoist_mj.cli import main
from hoist_mj.cli.benchmark_cmd import MAX_SEED, MAX_SEEDS, parse_seeds
from hoist_mj.errors import ParameterError
from hoist_mj.studies import benchmark
from hoist_mj.studies.benchmark_seeds import aggregate, markdown, overlaps, ranks, untunable_differences

SCENARIOS = """
[train.step]
scenario = { duration = 2.5 }
[heldout.bump_b]
faults = [ { kind = "bump", side = "B", position = 8.5, height = 0.015, length = 0.4 } ]
scenario = { duration = 2.5 }
[heldout.step_slow]
scenario = { duration = 3.0, speed = 7.0 }
"""
#: Laws with nothing to tune (the learned policy among them) and two with free parameters.
UNTUNABLE = ("none", "passive_on", "skyhook", "policy")
LAWS = ",".join((*UNTUNABLE, "fuzzy_skyhook", "pid"))


# ------------------------------------------------------------ parsing
@pytest.mark.parametrize("text, seeds", [
    ("0-4", [0, 1, 2, 3, 4]), ("0,3,7", [0, 3, 7]), ("0-2,7", [0, 1, 2, 7]), (" 5 , 1 ", [5, 1]), ("3-3", [3]),
    (f"{MAX_SEED}", [MAX_SEED]), (f"0-{MAX_SEEDS - 1}", list(range(MAX_SEEDS))),
])
def test_seeds_parse(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text, why", [
    ("-1", "not a seed"), ("3-1", "runs backwards"), ("a", "not a seed"), ("", "empty"), (" ", "empty"),
    ("1,,2", "empty"), ("1,1", "given twice"), ("0-3,2", "given twice"), (f"0-{MAX_SEEDS}", "more than"),
    (f"0-{MAX_SEED}", "more than"), (str(MAX_SEED + 1), "above"), ("1.5", "not a seed"), ("0x3", "not a seed"),
    ("1-", "not a seed"), ("-", "not a seed"), ("1-2-3", "not a seed"), ("²", "not a seed"), ("nan", "not a seed"),
])
def test_bad_seeds_are_refused_naming_the_flag(text, why):
    with pytest.raises(ParameterError, match=rf"^--seeds {text!r} is invalid: .*{why}.*allowed"):
        parse_seeds(text)


# ------------------------------------------------------------ aggregation, by hand
def _entry(score, tuned=None, chatter=0.0):
    return {"heldout_mean": score, "tuned_params": tuned or {}, "train_score": score,
            "heldout": {"a": {"score": score, "rms_reduction_pct": 50.0, "peak_reduction_pct": 40.0,
                              "damper_energy": 10.0, "chatter": chatter}}}


SCORES = {  # seed: law: held-out mean score
    0: {"active_skyhook": 0.10, "pid": 0.30, "fuzzy_skyhook": 0.35, "skyhook": 0.4, "passive_on": 0.5, "none": 1.0},
    1: {"active_skyhook": 0.12, "pid": 0.50, "fuzzy_skyhook": 0.38, "skyhook": 0.4, "passive_on": 0.5, "none": 1.0},
    2: {"active_skyhook": 0.11, "pid": 0.45, "fuzzy_skyhook": 0.60, "skyhook": 0.4, "passive_on": 0.5, "none": 1.0},
}
TUNABLE = ("active_skyhook", "pid", "fuzzy_skyhook")


def _boards(scores=SCORES):
    return {s: {"ideal": {"controllers": {n: _entry(v, {"x": 1.0} if n in TUNABLE else None, chatter=float(s))
                                          for n, v in row.items()}}} for s, row in scores.items()}


def test_the_aggregate_matches_the_hand_computation():
    agg = aggregate(_boards())
    b = agg["leaderboards"]["ideal"]
    assert agg["seeds"] == [0, 1, 2]
    pid, fz, sky, pon, act = (b["laws"][n] for n in ("pid", "fuzzy_skyhook", "skyhook", "passive_on", "active_skyhook"))
    # pid: 0.30, 0.50, 0.45 -> mean 1.25/3; sample std sqrt(0.0216667/2) (deviations -0.11667, 0.08333, 0.03333).
    assert pid["mean"] == pytest.approx(1.25 / 3, abs=1e-12)
    assert (pid["min"], pid["max"]) == (0.30, 0.50)
    assert pid["std"] == pytest.approx(math.sqrt((0.11666667 ** 2 + 0.08333333 ** 2 + 0.03333333 ** 2) / 2), rel=1e-6)
    # Ranks: seed 0 pid 2nd; seed 1 pid ties passive_on at 0.5 for 4th and 5th (4.5 each); seed 2 pid 3rd.
    assert b["rank_per_seed"][1]["pid"] == b["rank_per_seed"][1]["passive_on"] == 4.5
    assert pid["mean_rank"] == pytest.approx((2 + 4.5 + 3) / 3)
    assert fz["mean"] == pytest.approx(1.33 / 3) and fz["mean_rank"] == pytest.approx((3 + 2 + 5) / 3)
    assert sky["mean"] == 0.4 and sky["std"] == 0.0 and sky["mean_rank"] == pytest.approx(3.0)
    assert pon["mean_rank"] == pytest.approx((5 + 4.5 + 4) / 3)
    # First among the semi-active laws (not active_skyhook, not the passive ones): pid, fuzzy, skyhook once each.
    assert (pid["first_semi_active"], fz["first_semi_active"], sky["first_semi_active"]) == (1, 1, 1)
    assert act["first_semi_active"] is None and pon["first_semi_active"] is None and act["mean_rank"] == 1.0
    assert b["order"] == ["active_skyhook", "skyhook", "pid", "fuzzy_skyhook", "passive_on", "none"]
    assert overlaps(agg, "ideal") == [("skyhook", "pid"), ("pid", "fuzzy_skyhook"), ("fuzzy_skyhook", "passive_on")]
    assert pid["chatter"] == pytest.approx(1.0)  # the seed-mean of each seed's held-out mean (0, 1, 2)
    assert sky["seed_independent"] and not pid["seed_independent"] and not sky["tunable"] and pid["tunable"]
    assert untunable_differences(agg) == []
    text = markdown(agg, budget=20)
    assert "| `pid` | 0.417 | 0.300 | 0.500 | 0.104 | 3.2 | 1/3 |" in text
    assert "| `pid` | 0.300 (2) | 0.500 (4.5) | 0.450 (3) |" in text


def test_an_untunable_law_that_moves_with_the_seed_is_named():
    scores = {s: dict(row) for s, row in SCORES.items()}
    scores[2]["skyhook"] = 0.41
    assert untunable_differences(aggregate(_boards(scores))) == ["ideal: skyhook"]


def test_ranks_share_ties_and_leave_undefined_scores_unranked():
    assert ranks({"a": 0.2, "b": 0.1, "c": 0.2, "d": None, "e": 0.3}) == {"b": 1, "a": 2.5, "c": 2.5, "d": None,
                                                                          "e": 4}


def test_seeds_that_ran_other_laws_are_refused():
    boards = _boards()
    del boards[1]["ideal"]["controllers"]["pid"]
    with pytest.raises(ValueError, match="seed 1, leaderboard ideal: laws"):
        aggregate(boards)
    with pytest.raises(ValueError, match="at least one seed"):
        aggregate({})


# ------------------------------------------------------------ real runs (tiny budget, analytic plant)
def _run(out, scen, *extra):
    return main(["benchmark", "--scenarios", str(scen), "--budget", "3", "--plant", "analytic", "--workers", "1",
                 "--controllers", LAWS, "--leaderboards", "ideal,realistic", "--out", str(out), *extra])


@pytest.fixture(scope="module")
def seeded(tmp_path_factory):
    out = tmp_path_factory.mktemp("seeds")
    scen = out / "scen.toml"
    scen.write_text(SCENARIOS, encoding="utf-8")
    assert _run(out / "o", scen, "--seeds", "0,3") == 0
    return out, scen


def _board(folder, label):
    return json.loads((folder / label / "leaderboard.json").read_text(encoding="utf-8"))


@pytest.mark.slow
def test_laws_with_nothing_to_tune_are_identical_under_every_seed(seeded):
    """Each seed's folder has its own run store, so this compares independent simulations: the seed moves the
    tuning and nothing else."""
    out, _ = seeded
    for label in ("ideal", "realistic"):
        a, b = _board(out / "o" / "seed_0", label), _board(out / "o" / "seed_3", label)
        assert (a["seed"], b["seed"]) == (0, 3)
        for name in UNTUNABLE:
            assert a["controllers"][name]["tuned_params"] == {}
            assert a["controllers"][name]["heldout"] == b["controllers"][name]["heldout"], (label, name)
        # ... and the seed does move the tuning: the seeded samplers asked for other trials.
        assert a["controllers"]["pid"]["tuned_params"] != b["controllers"]["pid"]["tuned_params"]
    agg = json.loads((out / "o" / "seeds.json").read_text(encoding="utf-8"))  # strict JSON (no NaN tokens)
    for label in ("ideal", "realistic"):
        for name in UNTUNABLE:
            law = agg["leaderboards"][label]["laws"][name]
            assert law["seed_independent"] and law["min"] == law["max"] and law["std"] == 0.0


@pytest.mark.slow
def test_the_aggregate_is_that_of_the_seed_folders(seeded):
    out, _ = seeded
    agg = json.loads((out / "o" / "seeds.json").read_text(encoding="utf-8"))
    assert agg["seeds"] == [0, 3] and agg["budget"] == 3 and agg["folders"] == {"0": "seed_0", "3": "seed_3"}
    for label in ("ideal", "realistic"):
        scores = [_board(out / "o" / f"seed_{s}", label)["controllers"]["fuzzy_skyhook"]["heldout_mean"]
                  for s in (0, 3)]
        law = agg["leaderboards"][label]["laws"]["fuzzy_skyhook"]
        assert law["mean"] == pytest.approx(sum(scores) / 2, rel=1e-12)
        assert (law["min"], law["max"]) == (min(scores), max(scores))
        assert agg["leaderboards"][label]["per_seed"]["3"]["fuzzy_skyhook"] == scores[1]
    md = (out / "o" / "seeds.md").read_text(encoding="utf-8")
    assert "## ideal" in md and "## realistic" in md and "| law | seed 0 | seed 3 |" in md
    assert (out / "o" / "benchmark_seeds.png").stat().st_size > 1000


@pytest.mark.slow
def test_a_seed_folder_is_the_single_seed_benchmark(seeded, capsys):
    """``--seed 3`` into seed_3/ asks exactly the runs --seeds made there (all reused) and writes the same board."""
    out, scen = seeded
    before = {label: _board(out / "o" / "seed_3", label) for label in ("ideal", "realistic")}
    capsys.readouterr()
    assert _run(out / "o" / "seed_3", scen, "--seed", "3") == 0
    assert "(0 runs" in capsys.readouterr().out
    for label in ("ideal", "realistic"):
        after = _board(out / "o" / "seed_3", label)
        for board in (before[label], after):
            board.pop("wall_time_s"), board.pop("evaluations")
        assert after == before[label]


@pytest.mark.slow
def test_a_rerun_reuses_every_seed(seeded, capsys):
    out, scen = seeded
    capsys.readouterr()
    assert _run(out / "o", scen, "--seeds", "0,3") == 0
    assert "(0 runs" in capsys.readouterr().out


@pytest.mark.slow
def test_ctrl_c_leaves_the_finished_seeds_valid_and_a_rerun_resumes(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "scen.toml"
    scen.write_text(SCENARIOS, encoding="utf-8")
    real = benchmark.run_benchmark

    def interrupted(*a, seed=0, **kw):
        if seed == 1:
            raise KeyboardInterrupt
        return real(*a, seed=seed, **kw)

    monkeypatch.setattr(benchmark, "run_benchmark", interrupted)
    laws = "none,fuzzy_skyhook"
    args = ["benchmark", "--scenarios", str(scen), "--budget", "2", "--plant", "analytic", "--workers", "1",
            "--controllers", laws, "--leaderboards", "ideal", "--out", str(tmp_path / "o"), "--seeds", "0-1"]
    assert main(args) == 130
    assert "interrupted" in capsys.readouterr().err
    assert _board(tmp_path / "o" / "seed_0", "ideal")["seed"] == 0  # whole: written atomically
    assert json.loads((tmp_path / "o" / "seed_0" / "benchmark.json").read_text())["seed"] == 0
    assert not (tmp_path / "o" / "seeds.json").exists()
    monkeypatch.setattr(benchmark, "run_benchmark", real)
    assert main(args) == 0
    board0 = _board(tmp_path / "o" / "seed_0", "ideal")
    assert board0["evaluations"]["run"] == 0  # seed 0 entirely from its store
    assert json.loads((tmp_path / "o" / "seeds.json").read_text())["seeds"] == [0, 1]


@pytest.mark.slow
def test_json_prints_the_aggregate_as_strict_json(seeded, capsys):
    out, scen = seeded
    capsys.readouterr()
    assert _run(out / "o", scen, "--seeds", "0,3", "--json") == 0
    agg = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-strict JSON token {c}"))
    assert agg["seeds"] == [0, 3] and set(agg["leaderboards"]) == {"ideal", "realistic"}
