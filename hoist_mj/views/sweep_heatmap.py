"""Figure of a two-key sweep: RMS reduction against ``none`` over the grid, one panel per controller."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hoist_mj.studies.sweep import BASELINE, SweepResult, normalise, unit_of
from hoist_mj.views.plots import save_figure  # also selects the headless backend


def _tick(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def heatmap(result: SweepResult, grid: dict[str, Sequence], path: Path) -> Path | None:
    """RMS reduction (%) over a two-key grid, one panel per controller other than ``none``.

    Returns the PNG's path, or ``None`` (nothing drawn) when the grid does not
    have exactly two keys or no controller other than the baseline ran.  A
    cell without a reduction (failed case or failed baseline) reads "failed", one whose baseline is zero
    (no fault energy at that point) "n/a".
    """
    import matplotlib.pyplot as plt  # after hoist_mj.views.plots chose the backend

    keys = list(grid)
    if len(keys) != 2:
        return None
    ctrls = [c for c in dict.fromkeys(c.controller for c in result.cases) if c != BASELINE]
    if not ctrls:
        return None
    ys = [normalise(keys[0], v) for v in grid[keys[0]]]
    xs = [normalise(keys[1], v) for v in grid[keys[1]]]
    fig, axes = plt.subplots(1, len(ctrls), figsize=(4.2 * len(ctrls) + 1.0, 3.8), squeeze=False)
    vals = [r.get("rms_reduction_pct") for r in result.reductions.values()]
    lim = max([abs(v) for v in vals if v is not None and np.isfinite(v)] + [1.0])
    for ax, name in zip(axes[0], ctrls, strict=False):
        z = np.full((len(ys), len(xs)), np.nan)
        label = np.full((len(ys), len(xs)), "failed", dtype=object)
        for c in result.cases:
            if c.controller == name and c.key in result.reductions:
                y, x = c.point()
                value = result.reductions[c.key]["rms_reduction_pct"]
                z[ys.index(y), xs.index(x)] = np.nan if value is None else value
                label[ys.index(y), xs.index(x)] = "n/a" if value is None else f"{value:.1f}"  # n/a: zero baseline
        im = ax.imshow(z, origin="lower", cmap="RdBu", vmin=-lim, vmax=lim, aspect="auto")
        for i in range(len(ys)):
            for j in range(len(xs)):
                ax.text(j, i, label[i, j], ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(xs)), [_tick(v) for v in xs])
        ax.set_yticks(range(len(ys)), [_tick(v) for v in ys])
        ax.set_xlabel(f"{keys[1]} ({unit_of(keys[1])})")
        ax.set_ylabel(f"{keys[0]} ({unit_of(keys[0])})")
        ax.set_title(f"{name}: RMS reduction vs none (%)", fontsize=9)
        fig.colorbar(im, ax=ax, label="RMS reduction (%)")
    return save_figure(fig, path)
