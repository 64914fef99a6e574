"""Figures of a controller comparison (:func:`hoist_mj.studies.compare.compare`): Figs 18-20, Table 5 as bars."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hoist_mj.model.params import Config
from hoist_mj.sim.signals import SimResult
from hoist_mj.studies.metrics import PAPER_TABLE5
from hoist_mj.views import plots
from hoist_mj.views.plots import save_figure


def write_figures(results: dict[str, SimResult], config: Config, out: Path) -> list[Path]:
    """Displacement and acceleration of every run (Figs 18-19), each controller's currents (Fig 20), into ``out``."""
    out = Path(out)
    figs = [plots.displacement(results, config, out / "fig18_displacement.png"),
            plots.acceleration(results, config, out / "fig19_acceleration.png")]
    for name, res in results.items():
        if name != "none":
            figs.append(plots.currents(res, config, out / f"fig20_currents_{name}.png",
                                       title=f"Damper currents, {name}"))
    return figs


def table5_bars(summary: dict, path: Path) -> Path:
    """Bar chart of RMS and max per controller, ours beside the paper's."""
    import matplotlib.pyplot as plt

    names = list(summary["controllers"])
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for ax, key, label in ((axes[0], "rms", "RMS"), (axes[1], "max", "max")):
        ours = [summary["controllers"][n][key] for n in names]
        paper = [PAPER_TABLE5.get(n, {}).get(key, np.nan) for n in names]
        ax.bar(x - 0.2, ours, 0.4, label="hoist-mj (prototype)")
        ax.bar(x + 0.2, paper, 0.4, label="paper, Table 5")
        ax.set_xticks(x, names, rotation=25, ha="right", fontsize=8)
        ax.set_ylabel(f"{label} acceleration after the fault (m/s²)")
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=8)
    save_figure(fig, path, dpi=120)
    return path
