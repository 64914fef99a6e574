"""The diagnosis along the shaft: measured against re-simulated acceleration, the estimated guides, the faults.

Three panels sharing the height axis (m, the upper rollers' height for the
accelerations): the upper accelerometer of the record and of the
re-simulation; the estimated profiles (with strokes guide A and guide B, else
the centreline) with their 1-sigma bands; and each fault marked where it
starts, coloured by the survey band of the peak it causes without control.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hoist_mj.views.plots import plt, save_figure

BAND_COLOURS = {"acceptable": "tab:green", "poor": "tab:orange", "critical": "tab:red", "unknown": "0.5"}


def diagnosis_figure(path: str | Path, heights: np.ndarray, upper_offset: float, record, model, diagnosis,
                     title: str = "") -> Path:
    """Write the figure (PNG) to ``path``; ``heights`` the record's centre of mass heights (m), ``model`` the
    re-simulated record (or None), ``diagnosis`` a :class:`hoist_mj.studies.diagnosis.Diagnosis` with rated faults."""
    fig, (ax_a, ax_p, ax_f) = plt.subplots(3, 1, figsize=(12, 8), sharex=True,
                                           gridspec_kw={"height_ratios": [2, 2, 1]})
    z_top = heights + upper_offset
    ax_a.plot(z_top, record.acc_top - np.mean(record.acc_top), lw=0.5, color="0.4", label="record, upper level")
    if model is not None:
        ax_a.plot(z_top, model.acc_top - np.mean(model.acc_top), lw=0.7, color="tab:blue",
                  label="re-simulated (found faults, analytic model)")
    ax_a.set_ylabel("lateral acc. (m/s²)")
    ax_a.legend(fontsize=7, loc="upper right")
    prof = diagnosis.profile
    z = prof["position_m"]
    if "guide_a" in prof:
        for key, colour, label in (("guide_a", "tab:purple", "guide A"), ("guide_b", "tab:olive", "guide B")):
            y = 1e3 * prof[key]
            s = 1e3 * prof["guide_sigma"]
            ax_p.plot(z, y, lw=0.8, color=colour, label=f"{label} (into its rollers)")
            ax_p.fill_between(z, y - s, y + s, color=colour, alpha=0.2, lw=0)
    else:
        y, s = 1e3 * prof["c"], 1e3 * prof["c_sigma"]
        ax_p.plot(z, y, lw=0.8, color="tab:blue", label="centreline (+x towards guide B; long waves removed)")
        ax_p.fill_between(z, y - s, y + s, color="tab:blue", alpha=0.2, lw=0)
    ax_p.set_ylabel("estimated profile (mm)")
    ax_p.legend(fontsize=7, loc="upper right")
    for f in diagnosis.faults:
        colour = BAND_COLOURS.get(f.band, "0.5")
        lane = {"A": 1.0, "B": 0.0, "A|B": 0.5}[f.side]
        ax_f.plot([f.position], [lane], marker="v", color=colour, ms=7)
        ax_f.text(f.position, lane + 0.12, f"{f.kind} {1e3 * f.main_size:+.1f}", fontsize=6, rotation=60,
                  ha="left", va="bottom")
        for ax in (ax_a, ax_p):
            ax.axvline(f.position, color=colour, lw=0.6, alpha=0.5, zorder=0)
    for band, colour in BAND_COLOURS.items():
        if band != "unknown":
            ax_f.plot([], [], marker="v", ls="", color=colour, label=f"{band} without control")
    ax_f.set_yticks([0.0, 0.5, 1.0], ["guide B", "A or B", "guide A"])
    ax_f.set_ylim(-0.4, 2.6)  # room above the lanes for the labels and the legend
    ax_f.legend(fontsize=7, loc="upper right", ncol=3)
    ax_f.set_xlabel("height up the shaft (m): of the upper rollers for the accelerations, of the guide for the "
                    "profiles and faults")
    ax_a.set_title(title or "Diagnosis", fontsize=10)
    for ax in (ax_a, ax_p, ax_f):
        ax.grid(alpha=0.3)
    return save_figure(fig, path)
