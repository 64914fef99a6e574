"""The shaft survey's chart (:mod:`hoist_mj.studies.survey`): peaks per metre against the practitioners' bands."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hoist_mj.model.params import Config
from hoist_mj.studies.survey import RARE_FAULTS, G
from hoist_mj.views.plots import plt, save_figure  # the headless backend plots selects


def plot(table: dict, names: list[str], config: Config, path: Path, title: str = "") -> Path:
    """Peak |acceleration| and roller force per bin for each of ``names``, the faults marked; written to ``path``."""
    pos = table["position_m"]
    fig, (ax_a, ax_f) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    # Log scale: the bands (to 1 g) and a well-aligned shaft (hundredths of g) on one chart.
    every = np.concatenate([table[n]["peak_acc"] for n in names])
    every = every[np.isfinite(every) & (every > 0)]
    peak = float(every.max()) if every.size else G
    bottom = min(0.005 * G, 0.8 * float(np.percentile(every, 2))) if every.size else 0.005 * G
    top = max(1.0 * G, 1.5 * peak)
    for (lo, hi, colour, label) in ((bottom, 0.25 * G, "#d8f0d8", "acceptable (< 0.25 g)"),
                                     (0.25 * G, 0.5 * G, "#fbeccb", "poor (0.25-0.5 g)"),
                                     (0.5 * G, top, "#f6d0d0", "critical (> 0.5 g)")):
        ax_a.axhspan(lo, hi, color=colour, zorder=0, label=label)
    for n in names:
        ax_a.plot(pos, table[n]["peak_acc"], lw=0.9, label=n)
        ax_f.plot(pos, table[n]["peak_roller_force"] / 1e3, lw=0.9, label=n)
    ax_f.axhline(config.hoist.preload / 1e3, color="0.5", ls=":", lw=0.8, label="preload")
    # Faults: a tick per local fault along the bottom, a shaded span for a distributed one, and a
    # labelled line for the local kinds that are rare here (the many joints would hide the curves).
    colours = {"A": "tab:purple", "B": "tab:olive"}
    counts: dict[str, int] = {}
    for f in config.faults:
        counts[f.kind] = counts.get(f.kind, 0) + 1
    for f in config.faults:
        a, b = f.span()
        rare = not f.distributed and counts[f.kind] <= RARE_FAULTS
        for ax in (ax_a, ax_f):
            if f.distributed:
                ax.axvspan(a, b, color=colours[f.side], alpha=0.04, zorder=0)
            elif rare:
                ax.axvline(0.5 * (a + b), color=colours[f.side], lw=0.8, ls="--", alpha=0.8, zorder=0.5)
        if rare:
            ax_a.text(0.5 * (a + b), top * 0.8, f"{f.kind} {f.side}", rotation=90, fontsize=6, ha="right",
                      va="top", color=colours[f.side])
        if not f.distributed:
            ax_f.plot([0.5 * (a + b)], [0.0], marker="|", color=colours[f.side], ms=6, clip_on=False)
    ax_a.set_yscale("log")
    ax_a.set_ylim(bottom, top)
    ax_f.set_ylim(bottom=0.0)
    ax_a.set_ylabel("peak |lateral acc.| per metre (m/s²)")
    ax_f.set_ylabel("peak roller force per metre (kN)")
    ax_f.set_xlabel("height of the container's centre of mass (m); faults: guide A purple, B olive "
                    "(ticks: joints and local faults, shaded: irregularity)")
    ax_a.legend(loc="upper right", fontsize=7, ncol=2)
    ax_f.legend(loc="upper right", fontsize=7)
    ax_a.set_title(title or "Shaft survey", fontsize=10)
    for ax in (ax_a, ax_f):
        ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=110)
