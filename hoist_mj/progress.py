"""The one progress bar of the project (tqdm, on stderr, drawn only on a terminal).

Two forms of one bar: :func:`progress_bar` for work counted in items (sweep
cases, benchmark runs, dataset samples: ``bar.update(1)``), and
:class:`Progress`, a ``(done, total)`` callback for a run's ticks
(``hoist_mj.sim.loop.run(progress=...)``).  Both are silent off a terminal, so
logs and pipes get no control characters; a ``stream`` given explicitly is
always drawn on (tests).
"""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress_bar(label: str, total: int, done: int = 0, *, unit: str = "case", enabled: bool = True,
                 stream=None, count_failures: bool = True) -> tqdm:
    """``label |####      | 12/40 cases, 1 failed [00:10<00:25]``.

    ``done`` items (resumed) count towards the bar but not towards the rate,
    so the time left is extrapolated from the items run in this session.
    With ``count_failures`` the bar carries a failure count (:func:`advance`).
    """
    disable = (not enabled) or (None if stream is None else False)  # None: tqdm's own "only on a tty"
    postfix = "{postfix}" if count_failures else ""
    bar = tqdm(total=total, initial=done, desc=label, unit=unit, file=stream if stream is not None else sys.stderr,
               disable=disable, dynamic_ncols=True, smoothing=0.0, postfix="0 failed" if count_failures else None,
               bar_format="{desc} |{bar}| {n_fmt}/{total_fmt} " + unit + "s" + postfix
               + " [{elapsed}<{remaining}]")
    bar.failed = 0
    return bar


def advance(bar: tqdm, failed: bool = False) -> None:
    """One more item done (``failed``: one more failure on the bar's count)."""
    bar.failed += int(failed)
    if failed or bar.failed:
        bar.set_postfix_str(f"{bar.failed} failed", refresh=False)
    bar.update(1)


class Progress:
    """A ``(done, total)`` callback drawing one bar with the time left; ``close()`` ends its line."""

    def __init__(self, label: str, enabled: bool = True, stream=None):
        self.label, self.enabled, self.stream = label, enabled, stream
        self._bar: tqdm | None = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        if self._bar is None:
            disable = None if self.stream is None else False
            self._bar = tqdm(total=total, desc=self.label, file=self.stream if self.stream is not None else sys.stderr,
                             disable=disable, dynamic_ncols=True, smoothing=0.0,
                             bar_format="{desc} |{bar}| {percentage:5.1f}% [{elapsed}<{remaining}]")
        self._bar.total = total
        self._bar.update(min(done, total) - self._bar.n)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self.enabled = False
