"""The one progress bar (hoist_mj.progress): counts, failures, time left from this session, silent off a terminal."""

from __future__ import annotations

import io

from hoist_mj.progress import Progress, advance, progress_bar


def test_progress_bar_counts_failures_and_estimates_time_left_from_this_session():
    buf = io.StringIO()
    bar = progress_bar("sweep", total=4, done=1, stream=buf)
    assert "1/4 cases, 0 failed" in buf.getvalue()
    bar.start_t -= 2.0  # as if the one case run in this session took 2 s
    bar.last_print_t = bar.start_t
    advance(bar, failed=True)
    last = buf.getvalue().split("\r")[-1]
    assert "2/4 cases, 1 failed" in last
    # 1 case in 2 s (the resumed one does not count), 2 left: 4 s.
    assert "<00:04]" in last
    bar.close()


def test_progress_bar_is_silent_off_a_terminal(capsys):
    bar = progress_bar("sweep", total=2)  # stderr is captured here: not a terminal
    advance(bar, failed=False)
    bar.close()
    assert capsys.readouterr().err == ""


def test_the_tick_callback_draws_one_bar_and_ends_its_line():
    buf = io.StringIO()
    bar = Progress("compare (prototype)", stream=buf)
    for k in range(0, 101, 10):
        bar(k, 100)
    out = buf.getvalue()
    assert "compare (prototype)" in out and "100.0%" in out and out.endswith("\n")
    bar(50, 100)  # after its end a late call draws nothing
    assert buf.getvalue() == out


def test_the_tick_callback_is_silent_when_disabled_or_off_a_terminal(capsys):
    quiet = Progress("x", enabled=False, stream=io.StringIO())
    quiet(1, 2)
    assert quiet.stream.getvalue() == ""
    off = Progress("x")  # stderr is captured here: not a terminal
    off(1, 2)
    off.close()
    assert capsys.readouterr().err == ""
