"""The README's controller and environment examples run as written, and its commands exist."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_readme_controller_example_runs_as_written(tmp_path):
    text = README.read_text()
    block = text.split("<!-- readme-controller-example -->", 1)[1]
    code = re.search(r"```python\n(.*?)```", block, re.S).group(1)
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rms = float(re.search(r"RMS ([0-9.]+) m/s\^2", r.stdout).group(1))
    assert 0 < rms < 0.1677  # a damper that does anything useful beats no control (0.1677 m/s^2)
    assert (tmp_path / "out" / "groundhook.npz").is_file()


@pytest.mark.slow
def test_readme_environment_example_runs_as_written():
    """From the repository root, as the README's commands leave a user (the scenario path is relative)."""
    block = README.read_text().split("<!-- readme-env-example -->", 1)[1]
    code = re.search(r"```python\n(.*?)```", block, re.S).group(1)
    code += "\nassert obs.shape == (18,) and env.action_space.shape == (4,) and not terminated\n"
    r = subprocess.run([sys.executable, "-c", code], cwd=README.parent, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr


def test_readme_starts_with_the_two_commands():
    lines = [line for line in README.read_text().splitlines() if line.strip()]
    fence = lines.index("```bash")
    assert "hoist-mj compare" in lines[fence + 1] and "pip install -e" in lines[fence + 1]
    assert "pytest" in lines[fence + 2]
