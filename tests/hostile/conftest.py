"""The hostile-input suite, across every package: wrong types, zero, negative, NaN, inf, huge, missing or
misspelled keys, paths from another folder, files edited between runs, a full disk, Ctrl-C (COMMON.md's list).

Each test asserts the outcome: a one-line error naming the input, a warning, or the right number.  The
tests of a package's normal behaviour live in the package's own folder (tests/model, tests/sim, ...).
This file: the hostile tests' fixture, TOML files written in the test's own folder.
"""

from __future__ import annotations

import pytest


@pytest.fixture
def toml(tmp_path):
    """``toml(text, name)``: write a TOML file in ``tmp_path`` and return its path."""
    def write(text: str, name: str = "c.toml"):
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        return path
    return write
