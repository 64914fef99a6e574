"""Figures of the detector benchmark: the confusion matrices, and recall against fault size per detector."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hoist_mj.studies.dataset.spec import FAULT_KINDS
from hoist_mj.views.plots import plt, save_figure  # plt: the headless backend plots selects


def confusion(board: dict, split: str, path: Path) -> Path:
    """One panel per detector: true kind (rows, and false alarms) against predicted kind (columns, and misses)."""
    dets = board["splits"][split]["detectors"]
    names = list(dets)
    rows, cols = [*FAULT_KINDS, "false alarm"], [*FAULT_KINDS, "missed"]
    fig, axes = plt.subplots(1, len(names), figsize=(4.6 * len(names), 4.4), squeeze=False)
    for ax, n in zip(axes[0], names):
        c = dets[n]["confusion"]
        m = np.array([[c[r].get(q, 0) for q in cols] for r in rows], dtype=float)
        share = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
        ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
        for i in range(len(rows)):
            for j in range(len(cols)):
                if m[i, j]:
                    ax.text(j, i, f"{int(m[i, j])}", ha="center", va="center", fontsize=8,
                            color="white" if share[i, j] > 0.6 else "black")
        ax.set_xticks(range(len(cols)), cols, rotation=40, ha="right", fontsize=8)
        ax.set_yticks(range(len(rows)), rows, fontsize=8)
        ax.set_xlabel("predicted kind")
        ax.set_ylabel("true kind")
        ax.set_title(f"{n}", fontsize=9)
    fig.suptitle(f"{split}: counts (shade: share of the row)", fontsize=10)
    return save_figure(fig, path)


def recall_vs_size(board: dict, split: str, path: Path) -> Path:
    """One panel per fault kind: recall in each size band (mm), one line per detector."""
    dets = board["splits"][split]["detectors"]
    kinds = [k for k in FAULT_KINDS if any(dets[n]["recall_by_size"].get(k) for n in dets)]
    fig, axes = plt.subplots(1, max(len(kinds), 1), figsize=(3.3 * max(len(kinds), 1), 3.4), squeeze=False,
                             sharey=True)
    for ax, kind in zip(axes[0], kinds):
        for n, d in dets.items():
            bins = d["recall_by_size"].get(kind, [])
            x = [1e3 * b["centre_m"] for b in bins if b["recall"] is not None]
            y = [b["recall"] for b in bins if b["recall"] is not None]
            ax.plot(x, y, marker="o", lw=1.2, label=n)
        field = {"gap": "width", "bend": "amplitude"}.get(kind, "height")
        ax.set_xlabel(f"|{field}| (mm)")
        ax.set_title(kind, fontsize=9)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("recall")
    if kinds:
        axes[0][-1].legend(fontsize=7, loc="lower right")
    else:
        axes[0][0].text(0.5, 0.5, "no faults in this split", ha="center", va="center", transform=axes[0][0].transAxes)
    fig.suptitle(f"{split}: recall against fault size (equal size bands per kind)", fontsize=10)
    return save_figure(fig, path)
