"""One guide's face from all its faults: the offset, the roller-centre envelope, where each fault acts, its polyline.

Faults on one guide add: the face offset is the sum of their offsets (a step or
a ramp displaces everything above it; ``nan``, a missing face, wins).  The
roller-centre envelope (:mod:`hoist_mj.model.faults.base`) is the sum of the
faults' closed forms when every fault has one and no two lie within a roller
diameter of each other (then no roller touches two at once); otherwise it is
computed from the face sampled every ``R / GRID_PER_RADIUS`` over the faulted
stretch, with every face edge added as an exact point: at each query height,
the highest circle over the face points within ``R`` (no interpolation).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.faults.base import Fault, label_of

#: Envelope grid points per roller radius (error <= dz^2 / (8 R) = 0.5 um at R = 0.15 m).
GRID_PER_RADIUS = 200


@dataclass(frozen=True)
class Chords:
    """The face of one guide as straight pieces from (z0, y0) to (z1, y1) (m; y: offset into the rollers)."""

    z0: np.ndarray
    y0: np.ndarray
    z1: np.ndarray
    y1: np.ndarray

    def __len__(self) -> int:
        return len(self.z0)


class GuideProfile:
    """The face of guide ``side`` carrying ``faults`` (``(index, fault)`` pairs), for rollers of radius ``R`` (m)."""

    def __init__(self, side: str, faults: tuple[tuple[int, Fault], ...], roller_radius: float):
        self.side = side
        self.faults = tuple(faults)
        self.R = float(roller_radius)
        self._check_overlaps()
        self.final = float(sum(f.final for _, f in self.faults))
        self.exact = self._exact_applies()
        self._table = None if self.exact or not self.faults else self._sampled_table()

    # -- geometry ---------------------------------------------------------
    def offset(self, z: np.ndarray, left: bool = False) -> np.ndarray:
        """Face offset into the rollers (m) at heights ``z`` (m); ``nan`` where the face is missing."""
        z = np.asarray(z, dtype=float)
        out = np.zeros(z.shape)
        for _, f in self.faults:
            out = out + f.offset(z, left)
        return out

    def envelope(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roller-centre displacement into the roller (m) and its slope along the shaft (m/m) at heights ``z``."""
        z = np.asarray(z, dtype=float)
        if not self.faults:
            return np.zeros_like(z), np.zeros_like(z)
        if self.exact:
            if len(self.faults) == 1:  # the common case, bit for bit the fault's own closed form
                return self.faults[0][1].exact_envelope(z, self.R)
            y, s = np.zeros_like(z), np.zeros_like(z)
            for _, f in self.faults:
                yi, si = f.exact_envelope(z, self.R)
                y, s = y + yi, s + si
            return y, s
        return self._grid_envelope(z)

    def extents(self) -> list[tuple[float, float]]:
        """Per fault, heights (m) of the roller centre where its path starts and stops following the fault."""
        out = []
        for _, f in self.faults:
            if hasattr(f, "envelope_extent"):
                out.append(f.envelope_extent(self.R))
            else:
                a, b = f.span()
                out.append((a - self.R, b + self.R))
        return out

    def chords(self, z_lo: float, z_hi: float, segment_length: float) -> Chords:
        """The face from ``z_lo`` to ``z_hi`` (m) as straight pieces, at most ``segment_length`` (m) long
        where it is curved, split at every edge, none over a missing face; flat runs merged."""
        pts = [np.array([z_lo, z_hi])]
        for _, f in self.faults:
            pts.append(np.asarray(f.breaks(), dtype=float))
            pts.append(np.asarray(f.vertices(segment_length), dtype=float))
        z = np.unique(np.concatenate(pts))
        z = z[(z >= z_lo) & (z <= z_hi)]
        a, b = z[:-1], z[1:]
        y0, y1 = self.offset(a), self.offset(b, left=True)
        mid = self.offset(0.5 * (a + b))
        keep = ~(np.isnan(y0) | np.isnan(y1) | np.isnan(mid))
        a, b, y0, y1 = a[keep], b[keep], y0[keep], y1[keep]
        out: list[list[float]] = []
        for za, zb, ya, yb in zip(a, b, y0, y1):
            last = out[-1] if out else None
            if last is not None and last[2] == za and last[1] == last[3] == ya == yb:
                last[2] = zb  # the same flat continues
            else:
                out.append([za, ya, zb, yb])
        arr = np.array(out, dtype=float).reshape(-1, 4)
        return Chords(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3])

    def largest_offset(self) -> float:
        """Largest |offset| (m) of the face (on its edges, vertices and the envelope grid)."""
        if not self.faults:
            return 0.0
        z = [np.asarray(f.breaks() + tuple(f.span()), dtype=float) for _, f in self.faults]
        z.extend(np.asarray(f.vertices(self.R / 4), dtype=float) for _, f in self.faults)
        zz = np.concatenate(z)
        vals = np.concatenate([self.offset(zz), self.offset(zz, left=True)])
        return float(np.nanmax(np.abs(vals))) if np.any(np.isfinite(vals)) else 0.0

    # -- internals --------------------------------------------------------
    def _check_overlaps(self) -> None:
        local = sorted(((f.span(), i, f) for i, f in self.faults if not f.distributed), key=lambda t: t[0])
        for (s1, i1, f1), (s2, i2, f2) in itertools.pairwise(local):
            # Touching is fine, unless one has no face where they touch (a gap's rim must be face).
            at = np.array([s1[1]])
            holes = np.isnan(f1.offset(at, left=True)[0]) or np.isnan(f2.offset(at)[0])
            if s2[0] < s1[1] or (s2[0] == s1[1] and holes):
                raise ParameterError(
                    f"{label_of(f2, i2)} at {s2[0]:g}-{s2[1]:g} m on guide {self.side} overlaps "
                    f"{label_of(f1, i1)} at {s1[0]:g}-{s1[1]:g} m: allowed faults on one guide that do not "
                    "overlap (a distributed one, random or surveyed, may overlap any)")

    def _exact_applies(self) -> bool:
        if any(f.exact_envelope(np.zeros(1), self.R) is None for _, f in self.faults):
            return False
        spans = sorted(f.span() for _, f in self.faults)
        return all(b[0] - a[1] > 2.0 * self.R for a, b in itertools.pairwise(spans))

    def _sampled_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The face on a grid over the faulted stretch (``-inf``: no face) and its exact edge points."""
        R = self.R
        dz = R / GRID_PER_RADIUS
        lo = min(f.span()[0] for _, f in self.faults) - 3.0 * R
        hi = max(f.span()[1] for _, f in self.faults) + 3.0 * R
        n = int(np.ceil((hi - lo) / dz)) + 1
        zg = lo + dz * np.arange(n)
        y = self.offset(zg)
        zc = np.array(sorted({float(z) for _, f in self.faults for z in (*f.breaks(), *f.span())}))
        both = np.concatenate([zc, zc])
        yc = np.concatenate([self.offset(zc, left=True), self.offset(zc)])
        keep = np.isfinite(yc)
        cz, cy = both[keep], yc[keep]
        return zg, np.where(np.isnan(y), -np.inf, y), cz, cy

    def _grid_envelope(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Envelope at each query height directly: the best circle over the grid's face points within
        R and the exact edge points (no interpolation, so the kinks at arc ends stay sharp).  The
        slope is that circle's (envelope theorem)."""
        zg, yy, cz, cy = self._table
        R = self.R
        dz = zg[1] - zg[0]
        # Far up the shaft zg[1] - zg[0] carries rounding (R / dz = 200.0000000009 at 64 m): a plain ceil
        # would reach one sample past the grid's end for a query at its inner edge.
        K = int(np.ceil(R / dz - 1e-6))
        # The grid runs 3 R past every fault: nearer its ends the face is on its base line.
        y_out = np.where(z < 0.5 * (zg[0] + zg[-1]), 0.0, self.final).astype(float)
        s_out = np.zeros(z.shape)
        flat = z.reshape(-1)
        inside = np.nonzero((flat >= zg[0] + R) & (flat <= zg[-1] - R))[0]
        y_flat, s_flat = y_out.reshape(-1), s_out.reshape(-1)
        offs = np.arange(-K, K + 1)
        for start in range(0, len(inside), 2048):
            idx = inside[start:start + 2048]
            zq = flat[idx]
            rows = np.arange(len(idx))
            j = np.rint((zq - zg[0]) / dz).astype(int)[:, None] + offs[None, :]
            d = zq[:, None] - zg[j]
            inr = np.abs(d) < R
            cand = np.where(inr, yy[j] - R + np.sqrt(np.where(inr, R * R - d * d, 1.0)), -np.inf)
            best = np.clip(np.argmax(cand, axis=1), 1, 2 * K - 1)
            with np.errstate(invalid="ignore"):  # -inf where the face is missing
                c0, c1, c2 = cand[rows, best - 1], cand[rows, best], cand[rows, best + 1]
                # The contact point lies between samples: a parabola through the best three places it
                # (on a flat face exactly under the centre, so the slope there is exactly zero).
                curv = c0 - 2.0 * c1 + c2
                jb = j[rows, best]
                # ... unless the three straddle an edge (a face jump between samples: the corner decides).
                smooth = np.abs(yy[jb + 1] - yy[jb - 1]) <= 2.0 * dz
                ok = np.isfinite(c0) & np.isfinite(c2) & (curv < 0) & smooth
                shift = np.where(ok, np.clip(0.5 * (c0 - c2) / np.where(ok, curv, -1.0), -0.5, 0.5), 0.0)
                y_best = np.where(ok, c1 - 0.25 * (c0 - c2) * shift, c1)
            dz_best = d[rows, best] - shift * dz
            if len(cz):
                dc = zq[:, None] - cz[None, :]
                inc = np.abs(dc) < R
                candc = np.where(inc, cy[None, :] - R + np.sqrt(np.where(inc, R * R - dc * dc, 1.0)), -np.inf)
                bc = np.argmax(candc, axis=1)
                yc = candc[rows, bc]
                use_c = yc >= y_best
                y_best = np.where(use_c, yc, y_best)
                dz_best = np.where(use_c, dc[rows, bc], dz_best)
            y_flat[idx] = y_best
            s_flat[idx] = -dz_best / np.sqrt(np.clip(R * R - dz_best * dz_best, 1e-300, None))
        return y_flat.reshape(z.shape), s_flat.reshape(z.shape)


@functools.lru_cache(maxsize=32)
def guide_profile(side: str, faults: tuple[tuple[int, Fault], ...], roller_radius: float) -> GuideProfile:
    """The :class:`GuideProfile` of one guide (cached: the grid of a long irregular guide takes a second)."""
    return GuideProfile(side, faults, roller_radius)
