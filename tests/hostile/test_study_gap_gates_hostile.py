"""scripts/study_gap_gates.py refuses what would let the held-out seeds choose the gates, and a malformed
--detail, each with a one-line error naming the option, its value and what is allowed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "study_gap_gates.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("args, names", [
    (("--first-seed", "1000", "--shafts", "2"), ("--first-seed 1000", "seed 1001", "below 1000")),
    (("--first-seed", "990", "--shafts", "24"), ("--first-seed 990", "seed 1013", "below 1000")),
    (("--shafts", "0"), ("--shafts 0", ">= 1")),
    (("--first-seed", "-1"), ("--first-seed -1", ">= 0")),
    (("--detail", "7,5"), ("--detail '7,5'", "SUM,UPPER,LOWER", "sigmas")),
    (("--detail", "7,five,1.5"), ("--detail '7,five,1.5'", "SUM,UPPER,LOWER")),
    (("--detail", "7,5,nan"), ("--detail '7,5,nan'", "0-1000")),
])
def test_refused_with_one_line_naming_the_option(args, names):
    r = _run(*args)
    assert r.returncode == 2 and r.stdout == ""
    last = r.stderr.strip().splitlines()[-1]
    assert "Traceback" not in r.stderr
    for n in names:
        assert n in last, (n, last)
