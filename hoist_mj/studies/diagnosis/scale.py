"""The plant's own scale, read from the record: both shoe levels must see the same guide.

Each level's centreline is ``A + r B`` (:mod:`hoist_mj.studies.diagnosis.channels`),
where ``B`` is the part the assumed plant contributes: the tyre compressions
over the assumed ``k_r`` with strokes (``r = k_r(assumed) / k_r(true)``), the
buffer and tyre deflections from the assumed mass without (``r ~ m(true) /
m(assumed)``).  The lower shoes pass a height ``(l_h1 + l_h2) / v`` after the
upper ones (0.4-1.3 s here), half a period or more of the container's sway,
so the container's motion, and with it ``B``, differs between the two passes
of one height; the guide, and so the true centreline, does not.  Hence

    A_bottom(z) - A_top(z) + r (B_bottom(z) - B_top(z)) = drift(z) + noise

where ``drift`` is the difference of the two levels' slowly wandering twice
integrated accelerometers (hat functions every :data:`DRIFT_KNOTS` m of
shaft).  One linear least-squares fit gives ``r``, with no fault model at all:
the faults, the background irregularity and every other feature of the guide
cancel between the levels.  The narrowing cannot do this: the shoes' own
motion is fast (13 ms) and repeats at both passes, so its ``B`` is nearly the
same at both levels.
"""

from __future__ import annotations

import numpy as np
import scipy.ndimage

from hoist_mj.studies.diagnosis.channels import LEVELS, Channels
from hoist_mj.studies.diagnosis.detect import GRID, level_profile

#: Spacing (m) of the hat functions that carry the two levels' drift difference.
DRIFT_KNOTS = 10.0
#: Smoothing (m along the shaft, Gaussian sigma) of both sides of the relation before the fit.
SMOOTH_M = 0.1
#: Shortest stretch (m) seen by both levels for the scale to be read (else it stays 1).
MIN_COMMON = 20.0
#: The scale is read only within these bounds (a plant off by more is a wrong config, not a mismatch).
BOUNDS = (0.5, 2.0)


def estimate_scale(ch: Channels) -> dict:
    """``{"r": value, "se": standard error, "common_m": stretch used (m), "used": bool}``."""
    zb, zt = ch.z["bottom"], ch.z["top"]
    moving = ch.speed > 0.3
    if moving.sum() < 10:
        return {"r": 1.0, "se": float("nan"), "common_m": 0.0, "used": False}
    lo = max(zb[moving].min(), zt[moving].min()) + 1.0
    hi = min(zb[moving].max(), zt[moving].max()) - 1.0
    if hi - lo < MIN_COMMON:
        return {"r": 1.0, "se": float("nan"), "common_m": max(hi - lo, 0.0), "used": False}
    grid = np.arange(lo, hi, GRID)
    A = {lv: level_profile(ch.z[lv], ch.centreline_base[lv], ch.speed, grid) for lv in LEVELS}
    B = {lv: level_profile(ch.z[lv], ch.centreline_scaled[lv], ch.speed, grid) for lv in LEVELS}
    dA, dB = A["bottom"] - A["top"], B["bottom"] - B["top"]
    ok = np.isfinite(dA) & np.isfinite(dB)
    g, dA, dB = grid[ok], dA[ok], dB[ok]
    # The relation holds through any filter applied to both sides alike: a light smoothing along the shaft takes
    # out the noise in B (the damper's force from smoothed strokes above all), which would otherwise bias the
    # fitted r towards zero (errors in the regressor: 0.5-4 % here).
    dA = scipy.ndimage.gaussian_filter1d(dA, SMOOTH_M / GRID, mode="nearest")
    dB = scipy.ndimage.gaussian_filter1d(dB, SMOOTH_M / GRID, mode="nearest")
    knots = np.arange(g[0], g[-1] + DRIFT_KNOTS, DRIFT_KNOTS)
    hats = np.maximum(0.0, 1.0 - np.abs((g[:, None] - knots[None, :]) / DRIFT_KNOTS))
    D = np.column_stack([dB, hats])
    coef, *_ = np.linalg.lstsq(D, -dA, rcond=None)
    res = -dA - D @ coef
    # Grid points are far from independent (the channels are smoothed, the residual has long waves):
    # the error is scaled as if one sample in every 0.5 m counted.
    n_eff = max(len(g) * GRID / 0.5, 2.0)
    s2 = float(res @ res) / len(g)
    cov = np.linalg.pinv(D.T @ D) * len(g) / n_eff
    se = float(np.sqrt(max(cov[0, 0] * s2, 0.0)))
    r = float(coef[0])
    used = BOUNDS[0] <= r <= BOUNDS[1]
    return {"r": r if used else 1.0, "se": se, "common_m": float(hi - lo), "used": used, "raw": r}


#: Waves longer than this (m, Gaussian sigma) are taken out before the levels are compared (the integrated
#: accelerometers' drift, the long background).
AGREE_HIGHPASS_M = 2.0
#: Below this correlation of the two levels' short-wave profiles the heights are doubted.  Measured: 0.88-1.00
#: on 20 validation shafts (seeds 1000-1019, with and without strokes) and the example; 0.61-0.69 with the
#: example's cruise speed stated 6 m/s instead of 9, -0.14 with a constant speed for its trapezoid cycle.
AGREE_MIN = 0.75
#: Only a guide with features says anything: both levels' short-wave RMS (m) must exceed this (a record of
#: sensor noise alone gives 35-70 micrometres and a correlation near 0).
AGREE_MIN_RMS = 2e-4


def level_agreement(ch: Channels) -> dict:
    """How well the two shoe levels see the same guide at the same heights: the correlation of their shape
    channels (the narrowing with strokes, the centreline without) on one grid, long waves removed.
    ``{"correlation", "rms_m": (top, bottom), "common_m", "judged"}``; ``judged`` is False when the common
    stretch is under 5 m or a level's profile is below :data:`AGREE_MIN_RMS` (nothing to compare)."""
    moving = ch.speed > 0.3
    out = {"correlation": float("nan"), "rms_m": (0.0, 0.0), "common_m": 0.0, "judged": False}
    if moving.sum() < 10:
        return out
    lo = max(ch.z["bottom"][moving].min(), ch.z["top"][moving].min()) + 1.0
    hi = min(ch.z["bottom"][moving].max(), ch.z["top"][moving].max()) - 1.0
    out["common_m"] = float(max(hi - lo, 0.0))
    if hi - lo < 5.0:
        return out
    grid = np.arange(lo, hi, GRID)
    shape = ch.narrowing if ch.has_strokes else ch.centreline
    prof = [level_profile(ch.z[lv], shape(lv), ch.speed, grid) for lv in ("top", "bottom")]
    ok = np.isfinite(prof[0]) & np.isfinite(prof[1])
    if ok.sum() < 10:
        return out
    short = [x[ok] - scipy.ndimage.gaussian_filter1d(x[ok], AGREE_HIGHPASS_M / GRID, mode="nearest") for x in prof]
    rms = tuple(float(np.std(x)) for x in short)
    out["rms_m"] = rms
    if min(rms) < AGREE_MIN_RMS:
        return out
    out["correlation"] = float(np.corrcoef(short[0], short[1])[0, 1])
    out["judged"] = True
    return out
