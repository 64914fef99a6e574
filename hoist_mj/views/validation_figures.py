"""Figures of the prototype-against-analytic validation (:mod:`hoist_mj.studies.validate`): the paper's Figs 6-7."""

from __future__ import annotations

from pathlib import Path

from hoist_mj.studies.validate import SIGNALS
from hoist_mj.views.plots import plt, save_figure  # the headless backend plots selects

TITLES = {"displacement": "Container lateral displacement at the CoM (cf. paper Fig 6)",
          "acceleration": "Container lateral acceleration at the CoM (cf. paper Fig 7)"}


def overlay(path: Path, t, ref, test, label: str, unit: str, window: tuple[float, float], title: str) -> Path:
    """The analytic signal ``ref`` and the prototype's ``test`` over time: the whole run, and the first impact."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5))
    t0 = window[0] - 0.05
    zoom = (t >= t0) & (t <= window[0] + 0.4)
    for ax, sel, sub in ((axes[0], slice(None), "whole run"), (axes[1], zoom, "first impact")):
        ax.plot(t[sel], ref[sel], label="analytic (linear state space)", lw=1.4)
        ax.plot(t[sel], test[sel], "--", label="prototype (MuJoCo)", lw=1.1)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{label} ({unit})")
        ax.set_title(f"{title}: {sub}", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    return save_figure(fig, path, dpi=110)


def write_figures(report: dict, analytic, prototype, out: Path) -> list[Path]:
    """``displacement.png`` and ``acceleration.png`` in ``out`` from a validation ``report`` and its two runs."""
    out = Path(out)
    window = tuple(report["impact_window_s"])
    return [overlay(out / f"{key}.png", analytic.t, analytic[name], prototype[name], key, unit, window, TITLES[key])
            for key, (name, unit) in SIGNALS.items()]
