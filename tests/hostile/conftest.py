"""The hostile tests' fixture: TOML files written in the test's own folder."""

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
