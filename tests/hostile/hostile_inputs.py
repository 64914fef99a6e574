"""Inputs and checks the hostile tests share (imported by name: pytest puts this folder on the path)."""

from __future__ import annotations

#: 2.5 s at 9 m/s: the last shoe passes the default step (8.5 m) at 1.38 s.
SHORT = "[scenario]\nduration = 2.5\n"
NO_FAULT = "faults = []\n[scenario]\nduration = 2.5\n"
ZERO_STEP = "[fault]\nheight = 0.0\n[scenario]\nduration = 2.5\n"


def one_line_error(capsys) -> str:
    """The stderr of a command that must fail with one ``error:`` line (and nothing else)."""
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if ": error: " in line]
    assert len(errors) == 1 and "Traceback" not in "\n".join(err), err
    return errors[0]
