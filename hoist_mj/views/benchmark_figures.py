"""Figures of a controller benchmark: the Pareto view of RMS against peak, and the robustness per held-out shaft."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hoist_mj.views.plots import plt, save_figure  # plt: the headless backend plots selects


def _mean(board: dict, name: str, key: str) -> float:
    return float(np.mean([h[key] for h in board["controllers"][name]["heldout"].values()]))


def pareto(board: dict, path: Path) -> Path:
    """Held-out mean RMS reduction against peak reduction (%), one marker per law, its size the current chatter."""
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    names = list(board["controllers"])
    chat = np.array([_mean(board, n, "chatter") for n in names])
    sizes = 30 + 400 * chat / max(chat.max(), 1e-9)
    for n, s in zip(names, sizes, strict=True):
        x, y = _mean(board, n, "rms_reduction_pct"), _mean(board, n, "peak_reduction_pct")
        ax.scatter([x], [y], s=s, alpha=0.6, edgecolor="k")
        ax.annotate(n, (x, y), textcoords="offset points", xytext=(6, 4), fontsize=8)
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axvline(0, color="0.6", lw=0.8)
    ax.set_xlabel("RMS reduction against no control, held-out mean (%)")
    ax.set_ylabel("peak |a| reduction against no control, held-out mean (%)")
    ax.set_title(f"{board['leaderboard']} leaderboard: held-out shafts (marker size = current chatter, A/s)",
                 fontsize=10)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def robustness(board: dict, path: Path) -> Path:
    """Held-out score (1 = no control, lower is better) of each law on each held-out scenario."""
    names = sorted(board["controllers"], key=lambda n: board["controllers"][n]["heldout_mean"])
    scen = board["scenarios"]["heldout"]
    fig, ax = plt.subplots(figsize=(9, 4.8))
    width = 0.8 / len(scen)
    x = np.arange(len(names))
    for j, s in enumerate(scen):
        ax.bar(x + (j - (len(scen) - 1) / 2) * width, [board["controllers"][n]["heldout"][s]["score"] for n in names],
               width, label=s)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("score (1 = no control; lower is better)")
    ax.set_title(f"{board['leaderboard']} leaderboard: score on each held-out scenario", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, path)


def seeds(agg: dict, path: Path) -> Path:
    """Per law the held-out mean score over the tuner seeds: a min–max bar, the mean marked, the seeds as dots,
    one bar per leaderboard (hardware); laws in the order of the first leaderboard's mean."""
    labels = list(agg["leaderboards"])
    first = agg["leaderboards"][labels[0]]
    names = [n for n in first["order"] if first["laws"][n]["mean"] is not None]
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(names) + 1.6))
    y = np.arange(len(names))
    step = 0.7 / max(len(labels), 1)
    for j, label in enumerate(labels):
        b = agg["leaderboards"][label]
        off = (j - (len(labels) - 1) / 2) * step
        color = f"C{j}"
        for i, n in enumerate(names):
            law = b["laws"].get(n)
            if law is None or law["mean"] is None:
                continue
            ax.plot([law["min"], law["max"]], [i + off] * 2, color=color, lw=4, alpha=0.45, solid_capstyle="butt")
            dots = [v for v in (b["per_seed"][s].get(n) for s in b["per_seed"]) if v is not None]
            ax.plot(dots, [i + off] * len(dots), "|", color=color, ms=7)
            ax.plot([law["mean"]], [i + off], "o", color=color, ms=5,
                    label=f"{label}: mean, min–max over seeds" if i == 0 else None)
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.set_yticks(y, names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("held-out mean score (1 = no control; lower is better)")
    ax.set_title(f"benchmark over {len(agg['seeds'])} tuner seeds ({', '.join(map(str, agg['seeds']))}): "
                 "min–max bar, mean dot, seeds as ticks", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")  # the best laws sit left, no control at the bottom
    ax.grid(alpha=0.3, axis="x")
    return save_figure(fig, path)
