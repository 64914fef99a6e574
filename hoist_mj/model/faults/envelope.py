"""The roller-centre envelope of a sampled guide face: at each centre height, the highest circle of radius R
over the face points within R, and where on the face it touches.

The face is given as uniform samples over one or more stretches, each with its own spacing (the whole
faulted stretch every ``R / GRID_PER_RADIUS``, and more finely over a fault whose shape turns faster
than that resolves: :meth:`Fault.feature_length`), plus exact points: every edge with both its limits,
the ends of each fault, and the points a kind names (:meth:`Fault.exact_points`: a bump's crest, a
survey's points).  On a uniform stretch the contact point lies between samples: a parabola through the
best three circles places it, unless an edge lies between them (then the samples decide).

``within = (lo, hi)`` restricts the face to one *piece*, the stretch between two edges: its open
interior and, at each end, the limit of the face from inside the piece.  The prototype builds each
piece near a roller as its own box (``hoist_mj.sim.guide_faces``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Queries per vectorised batch (bounded memory: batch x window candidates).
_BATCH = 2048


@dataclass(frozen=True)
class Stretch:
    """The face sampled uniformly: ``y[j]`` at ``z0 + j * dz`` (m; ``-inf`` where the face is missing);
    ``edge[j]``: samples ``j - 1 .. j + 1`` are not one smooth, resolved face (an edge lies between them,
    the face turns too fast there, or a finer stretch holds that fault): no interpolation there."""

    z0: float
    dz: float
    y: np.ndarray
    edge: np.ndarray
    _R: float  # the roller radius the window maximum is taken over (m)

    @property
    def z1(self) -> float:
        return self.z0 + self.dz * (len(self.y) - 1)

    def window_max(self) -> np.ndarray:
        """Per sample, the highest face sample within one roller radius (computed once)."""
        cached = self.__dict__.get("_window_max")
        if cached is None:
            from scipy.ndimage import maximum_filter1d
            K = int(np.ceil(self._R / self.dz))
            cached = maximum_filter1d(self.y, size=2 * K + 1, mode="nearest")
            object.__setattr__(self, "_window_max", cached)
        return cached


@dataclass(frozen=True)
class SampledFace:
    """Uniform stretches and exact points of one guide face (see the module docstring).

    ``pz`` (sorted), ``py``: exact points (m); ``side``: -1 the limit from below an edge, +1 from
    above, 0 a point where the face is continuous.
    """

    stretches: tuple[Stretch, ...]
    pz: np.ndarray
    py: np.ndarray
    side: np.ndarray

    def contact(self, z: np.ndarray, R: float, within: tuple[float, float] | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """Highest circle centre ``y`` (m, ``-inf`` where no face point lies within R) at heights ``z``
        and ``u``, the contact point's height minus ``z`` (m).  ``within``: one piece ``(lo, hi)`` for every
        query, or an array of each per query."""
        z = np.asarray(z, dtype=float).reshape(-1)
        lo, hi = within if within is not None else (-np.inf, np.inf)
        lo, hi = np.broadcast_to(np.asarray(lo, float), z.shape), np.broadcast_to(np.asarray(hi, float), z.shape)
        best = np.full(z.shape, -np.inf)
        u = np.zeros(z.shape)
        for s in self.stretches:
            _on_stretch(s, z, R, lo, hi, best, u)
        _on_points(self.pz, self.py, self.side, z, R, lo, hi, best, u)
        return best, u


def _keep(best: np.ndarray, u: np.ndarray, idx: np.ndarray, y: np.ndarray, uu: np.ndarray) -> None:
    better = y > best[idx]
    best[idx[better]] = y[better]
    u[idx[better]] = uu[better]


def _on_stretch(s: Stretch, z, R, lo, hi, best, u) -> None:
    n = len(s.y)
    idx_all = np.nonzero((z > s.z0 - R) & (z < s.z1 + R))[0]
    if not len(idx_all):
        return
    K = int(np.ceil(R / s.dz))
    if 2 * K + 1 >= n:  # a short stretch: every sample is a candidate
        for start in range(0, len(idx_all), _BATCH):
            idx = idx_all[start:start + _BATCH]
            _best_in(s, z[idx], np.zeros(len(idx), dtype=int), n, R, lo[idx], hi[idx], best, u, idx)
        return
    # Only samples that can beat the face under the centre: a circle drops by at least d^2 / (2 R) at
    # d from the centre, so the contact lies within sqrt(2 R (highest face within R - a lower bound)).
    zq, lq, hq = z[idx_all], lo[idx_all], hi[idx_all]
    j0 = np.clip(np.rint((zq - s.z0) / s.dz).astype(int), 0, n - 1)
    low = np.full(len(idx_all), -np.inf)
    for dj in (-1, 0, 1):
        j = np.clip(j0 + dj, 0, n - 1)
        zj = s.z0 + s.dz * j
        d = zq - zj
        ok = (np.abs(d) < R) & (zj > lq) & (zj < hq) & np.isfinite(s.y[j])
        low = np.maximum(low, np.where(ok, s.y[j] - R + np.sqrt(np.where(ok, R * R - d * d, 1.0)), -np.inf))
    with np.errstate(invalid="ignore"):
        reach = np.sqrt(2.0 * R * np.maximum(s.window_max()[j0] - low, 0.0)) / s.dz + 3.0
    half = np.where(np.isfinite(reach), np.minimum(np.ceil(reach), K), K).astype(int)
    # Batches of similar half-widths (powers of two), each as one array operation.
    level = np.minimum(np.ceil(np.log2(np.maximum(half, 1))).astype(int), int(np.ceil(np.log2(K))))
    for lev in np.unique(level):
        sel = np.nonzero(level == lev)[0]
        w = min(2 * min(2 ** int(lev), K) + 1, n)
        for start in range(0, len(sel), _BATCH):
            part = sel[start:start + _BATCH]
            first = np.clip(j0[part] - (w // 2), 0, n - w)
            _best_in(s, zq[part], first, w, R, lq[part], hq[part], best, u, idx_all[part])


def _best_in(s: Stretch, zq, first, width, R, lo, hi, best, u, idx) -> None:
    """The best circle over samples ``first .. first + width - 1`` of stretch ``s`` for each query."""
    j = first[:, None] + np.arange(width)[None, :]
    zj = s.z0 + s.dz * j
    d = zq[:, None] - zj
    yj = s.y[j]
    ok = (np.abs(d) < R) & (zj > lo[:, None]) & (zj < hi[:, None]) & np.isfinite(yj)
    cand = np.where(ok, yj - R + np.sqrt(np.where(ok, R * R - d * d, 1.0)), -np.inf)
    rows = np.arange(len(zq))
    b = np.argmax(cand, axis=1)
    c1 = cand[rows, b]
    found = np.isfinite(c1)
    y_b, u_b = c1.copy(), -d[rows, b]
    inner = found & (b > 0) & (b < width - 1)
    bi = np.clip(b, 1, width - 2)
    c0, c2 = cand[rows, bi - 1], cand[rows, bi + 1]
    with np.errstate(invalid="ignore"):
        curv = c0 - 2.0 * c1 + c2
        # The contact lies between samples: a parabola through the best three places it (on a flat
        # face exactly under the centre), unless an edge lies between them.
        jb = j[rows, bi]
        fit = (inner & np.isfinite(c0) & np.isfinite(c2) & (curv < 0) & ~s.edge[jb]
               & (np.abs(d[rows, bi]) < 0.9 * R))
        shift = np.where(fit, np.clip(0.5 * (c0 - c2) / np.where(fit, curv, -1.0), -0.5, 0.5), 0.0)
        y_b = np.where(fit, c1 - 0.25 * (c0 - c2) * shift, y_b)
    u_b = u_b + shift * s.dz
    _keep(best, u, idx[found], y_b[found], u_b[found])


def _on_points(pz, py, side, z, R, lo, hi, best, u) -> None:
    if not len(pz):
        return
    a = np.searchsorted(pz, z - R, side="right")
    b = np.searchsorted(pz, z + R, side="left")
    has = np.nonzero(b > a)[0]
    if not len(has):
        return
    for start in range(0, len(has), _BATCH):
        idx = has[start:start + _BATCH]
        w = int(np.max(b[idx] - a[idx]))
        j = a[idx, None] + np.arange(w)[None, :]
        valid = j < b[idx, None]
        j = np.minimum(j, len(pz) - 1)
        d = z[idx, None] - pz[j]
        pj, sj, lq, hq = pz[j], side[j], lo[idx, None], hi[idx, None]
        inside = ((pj > lq) & (pj < hq)) | ((pj == lq) & (sj >= 0)) | ((pj == hq) & (sj <= 0))
        ok = valid & inside & np.isfinite(py[j]) & (np.abs(d) < R)
        cand = np.where(ok, py[j] - R + np.sqrt(np.where(ok, R * R - d * d, 1.0)), -np.inf)
        k = np.argmax(cand, axis=1)
        rows = np.arange(len(idx))
        y = cand[rows, k]
        found = np.isfinite(y)
        _keep(best, u, idx[found], y[found], -d[rows, k][found])


def slope_of(u: np.ndarray, R: float) -> np.ndarray:
    """Slope (m/m) of the envelope whose contact lies ``u`` (m) along the shaft from the centre: the
    circle's own slope there (envelope theorem), ``u / sqrt(R^2 - u^2)``."""
    return u / np.sqrt(np.clip(R * R - u * u, 1e-300, None))
