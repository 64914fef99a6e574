"""Render: fps bounded before any run, with the reason; the rate written is the one the frames have."""

from __future__ import annotations

import pytest

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import default_config


def _ticks():
    pytest.importorskip("PIL")
    from hoist_mj.views.render import frame_ticks
    return frame_ticks


@pytest.mark.parametrize("fps, gif, match", [
    (0.1, False, r"fps = 0.1 frames/s is invalid: allowed 1 \(two frames in the rendered 1.00-3.00 s\)"),
    (1e9, False, r"to 1000 \(one frame per 0.001 s control tick"),
    (60.0, True, r"to 50 for a \.gif \(its delays are whole hundredths of a second"),
    (float("nan"), False, "is invalid"),
])
def test_fps_outside_what_the_run_and_file_can_show_is_refused(fps, gif, match):
    with pytest.raises(ParameterError, match=match):
        _ticks()(fps, default_config(), 1.0, 3.0, gif)


@pytest.mark.parametrize("fps, gif, ticks", [(1000.0, False, 1), (25.0, False, 40), (30.0, False, 33),
                                             (30.0, True, 30), (50.0, True, 20)])
def test_frames_land_on_ticks_and_a_gif_on_whole_hundredths(fps, gif, ticks):
    # 30 fps on a .gif: 33.3 ms is no whole number of hundredths; 30 ms (33.3 fps) is, and is what it reports.
    assert _ticks()(fps, default_config(), 1.0, 3.0, gif) == ticks


def test_frames_that_would_not_fit_in_memory_are_refused_before_any_run(tmp_path, monkeypatch):
    pytest.importorskip("PIL")
    from hoist_mj.views import render as render_module

    monkeypatch.setattr(render_module, "record_frames", lambda *a, **k: pytest.fail("ran"))
    with pytest.raises(ParameterError, match=r"width x height = 100000 x 720 px is invalid for \d+ frames: they "
                                             r"need [\d.]+ GB of memory, allowed up to 2 GB"):
        render_module.render(default_config(), tmp_path / "a.mp4", controller="none", width=100000, height=720)
