"""Where the faults are: the profile along the shaft, multi-scale change statistics, and the greedy search.

Both shoe levels pass the same guide, so each level's shape channel (the
narrowing with strokes, the centreline without) is put on one grid of heights
(``GRID`` m) and the two are averaged where both reach.  On that profile, at
each scale ``L`` of :data:`SCALES`, two statistics are computed:

* an edge, ``mean over [z, z + L] - mean over [z - L, z]`` (a step, a ramp);
* a bump, ``mean over |s - z| < L/2`` minus the mean of the two flanking
  half-windows (a bump, a bend, a dent).

Each is divided by a robust spread of itself along the shaft (the median
absolute deviation: noise and background irregularity at that scale, not the
rare faults).  The strongest statistic above the thresholds starts a fit of
every kind there (:mod:`hoist_mj.studies.diagnosis.fit`); the best kind by BIC
is kept if its size clears :data:`MIN_SIZE` and its own significance, it is
subtracted from every channel, and the search goes on until nothing stands out.
"""

from __future__ import annotations

import numpy as np

from hoist_mj.studies.diagnosis.channels import LEVELS, slow_part

#: Profile grid (m).
GRID = 0.01
#: Statistic scales (m): from the shortest bump to a guide length.
SCALES = (0.1, 0.2, 0.4, 0.8, 1.6, 3.2)
#: A statistic this many robust spreads out starts a fit.
START_SIGMAS = 6.0
#: Smallest fault size (m) reported: below it, a fitted fault is taken for background irregularity.
MIN_SIZE = 0.0015
#: Time constant (s) of the high-pass that takes the integration drift out of a centreline profile.
DRIFT_S = 1.0


def level_profile(z: np.ndarray, x: np.ndarray, speed: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``x`` sampled along ``z`` (m) put on ``grid`` (nan where the level does not reach while moving)."""
    moving = speed > 0.3
    if moving.sum() < 2:
        return np.full(grid.shape, np.nan)
    zm, xm = z[moving], x[moving]
    keep = np.concatenate([[True], np.diff(zm) > 0])
    zm, xm = zm[keep], xm[keep]
    out = np.interp(grid, zm, xm, left=np.nan, right=np.nan)
    return out


def combined_profile(fitter, name: str, grid: np.ndarray, detrend: bool) -> np.ndarray:
    """The two levels' residual channel ``name`` on ``grid``, averaged where both reach."""
    rows = []
    for lv in LEVELS:
        x = fitter.data[(lv, name)]
        if detrend:
            x = x - slow_part(x, DRIFT_S / fitter.dt)
        rows.append(level_profile(fitter.z[lv], x, fitter.speed, grid))
    stack = np.vstack(rows)
    with np.errstate(invalid="ignore"):
        return np.nanmean(stack, axis=0) if np.any(np.isfinite(stack)) else stack[0]


def _box_mean(p: np.ndarray, width: int) -> np.ndarray:
    """Mean of ``p`` over ``width`` grid points starting at each point (nan-aware: nan where any is nan)."""
    c = np.concatenate([[0.0], np.cumsum(np.nan_to_num(p))])
    bad = np.concatenate([[0], np.cumsum(~np.isfinite(p))])
    n = len(p)
    out = np.full(n, np.nan)
    if width >= n:
        return out
    s = (c[width:] - c[:-width]) / width
    ok = (bad[width:] - bad[:-width]) == 0
    out[:n - width + 1] = np.where(ok, s, np.nan)
    return out


def statistics(p: np.ndarray) -> list[tuple[str, float, np.ndarray]]:
    """``(kind of statistic, scale m, values on the grid)`` for every scale: edges and bumps (m)."""
    out = []
    n = len(p)
    for L in SCALES:
        w = max(int(round(L / GRID)), 2)
        h = max(w // 2, 1)
        m = _box_mean(p, w)  # mean over [i, i + w)
        edge = np.full(n, np.nan)
        if n > 2 * w:  # a stretch shorter than two windows has no edge at this scale (a short record)
            edge[w:n - w] = m[w:n - w] - m[0:n - 2 * w]
        mh = _box_mean(p, h)
        bump = np.full(n, np.nan)
        i = np.arange(w, n - w)
        centre = m[i - h]
        flanks = 0.5 * (mh[i - w] + mh[i + h])
        bump[i] = centre - flanks
        out.append(("edge", L, edge))
        out.append(("bump", L, bump))
    return out


def robust_spread(x: np.ndarray) -> float:
    v = x[np.isfinite(x)]
    if v.size < 10:
        return float("inf")
    return float(max(1.4826 * np.median(np.abs(v - np.median(v))), 1e-7))


def strongest(p: np.ndarray, grid: np.ndarray, spreads: dict | None = None, exclude: list | None = None):
    """The most significant statistic on profile ``p``: ``(score, kind, scale, z, value)`` or None.

    ``spreads`` (per (kind, scale)) are kept from the first call, so a profile cleaned of its
    faults is not judged against its own, smaller spread.  ``exclude``: ``(z_lo, z_hi)`` stretches
    already tried without a fault being accepted.
    """
    best = None
    for kind, L, stat in statistics(p):
        key = (kind, L)
        if spreads is not None and key in spreads:
            s = spreads[key]
        else:
            s = robust_spread(stat)
            if spreads is not None:
                spreads[key] = s
        score = np.abs(stat) / s
        score = np.where(np.isfinite(score), score, 0.0)
        if exclude:
            for a, b in exclude:
                score[(grid >= a) & (grid <= b)] = 0.0
        i = int(np.argmax(score))
        if best is None or score[i] > best[0]:
            best = (float(score[i]), kind, L, float(grid[i]), float(stat[i]))
    return best
