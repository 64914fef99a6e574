"""``hoist-mj benchmark --seeds``: every bad list refused in one line naming the flag, before any run and before
--out is made; --seed and --seeds together refused."""

from __future__ import annotations

import pytest
from hostile_inputs import one_line_error

from hoist_mj.cli.main import main
from hoist_mj.studies import benchmark

SCEN = "[train.a]\nscenario = { duration = 2.5 }\n[heldout.b]\nscenario = { duration = 2.5 }\n"


@pytest.fixture
def no_runs(monkeypatch):
    def forbidden(ev):
        raise AssertionError("a run started before every input was checked")
    monkeypatch.setattr(benchmark, "evaluate", forbidden)


@pytest.mark.parametrize("extra, match", [
    (("--seeds", "-1"), "--seeds '-1' is invalid: '-1' is not a seed or a range"),
    (("--seeds", "3-1"), "--seeds '3-1' is invalid: the range '3-1' runs backwards"),
    (("--seeds", "a"), "--seeds 'a' is invalid: 'a' is not a seed"),
    (("--seeds", ""), "--seeds '' is invalid: an empty seed"),
    (("--seeds", "2,2"), "--seeds '2,2' is invalid: seed(s) 2 given twice"),
    (("--seeds", "0-4294967295"), "--seeds '0-4294967295' is invalid: more than 50 seeds"),
    (("--seeds", "4294967296"), "--seeds '4294967296' is invalid: 4294967296 is above 4294967295"),
    (("--seed", "1", "--seeds", "0-2"), "--seed 1 and --seeds '0-2' are mutually exclusive"),
    (("--seed", "0", "--seeds", "0"), "--seed 0 and --seeds '0' are mutually exclusive"),
])
def test_bad_seeds_are_refused_first(tmp_path, toml, capsys, no_runs, extra, match):
    f = toml(SCEN, "scen.toml")
    rc = main(["benchmark", "--scenarios", str(f), "--budget", "1", "--plant", "analytic", "--workers", "1",
               "--controllers", "none,pid", "--leaderboards", "ideal", "--out", str(tmp_path / "o"), *extra])
    assert rc == 2
    line = one_line_error(capsys)
    assert match in line and "allowed" in line, line
    assert not (tmp_path / "o").exists()
