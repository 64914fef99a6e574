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
from hoist_mj.model.faults.envelope import SampledFace, Stretch, slope_of
from hoist_mj.model.fields import value_error

#: Envelope grid points per roller radius (error <= dz^2 / (8 R) = 0.5 um at R = 0.15 m).
GRID_PER_RADIUS = 200
#: Samples per :meth:`Fault.feature_length` (the length over which its shape turns by a radian) where
#: the R / GRID_PER_RADIUS grid is coarser than that: a short bump or bend, short waves of a random guide.
SAMPLES_PER_FEATURE = 16
#: Most face samples one guide may need (memory ~ 16 bytes each; a 500 m guide at R / 200: 0.7 million).
MAX_FACE_SAMPLES = 6_000_000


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
        self._face: SampledFace | None = None
        if not self.exact and self.faults:
            self._face = self._sampled_face()

    # -- geometry ---------------------------------------------------------
    def offset(self, z: np.ndarray, left: bool = False) -> np.ndarray:
        """Face offset into the rollers (m) at heights ``z`` (m); ``nan`` where the face is missing."""
        z = np.asarray(z, dtype=float)
        out = np.zeros(z.shape)
        for _, f in self.faults:
            out = out + f.offset(z, left)
        return out

    def envelope(self, z: np.ndarray, within: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Roller-centre displacement into the roller (m) and its slope along the shaft (m/m) at heights ``z``.

        ``within = (lo, hi)``: the envelope of one piece of the face alone (:meth:`pieces`; ``-inf``
        where none of it lies within a roller radius); ``lo`` and ``hi`` may be arrays, one per height.
        """
        z = np.asarray(z, dtype=float)
        if not self.faults and within is None:
            return np.zeros_like(z), np.zeros_like(z)
        elif self.exact and within is None:
            if len(self.faults) == 1:  # the common case, bit for bit the fault's own closed form
                return self.faults[0][1].exact_envelope(z, self.R)
            y, s = np.zeros_like(z), np.zeros_like(z)
            for _, f in self.faults:
                yi, si = f.exact_envelope(z, self.R)
                y, s = y + yi, s + si
            return y, s
        y, u = self.contact(z, within)
        return y, slope_of(u, self.R)

    def contact(self, z: np.ndarray, within: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Envelope (m, as :meth:`envelope`) from the sampled face, and where the roller touches the face: the
        contact's height minus ``z`` (m).  The face is sampled on first use if its envelope has closed forms."""
        z = np.asarray(z, dtype=float)
        return self._grid_envelope(z, within)

    def edges(self) -> np.ndarray:
        """Heights (m) where the face jumps or starts or stops (an open joint's ends), sorted."""
        if not self.faults:
            return np.zeros(0)
        zb = np.unique(np.array([b for _, f in self.faults for b in f.breaks()], dtype=float))
        if not len(zb):
            return zb
        lo, hi = self.offset(zb, left=True), self.offset(zb)
        jump = np.isnan(lo) | np.isnan(hi) | (lo != hi)
        return zb[jump]

    def pieces(self) -> list[tuple[float, float]]:
        """The face as pieces between its edges, ``(lo, hi)`` in m (open ends: +-inf), none over a missing face."""
        bounds = np.concatenate([[-np.inf], self.edges(), [np.inf]])
        a, b = bounds[:-1], bounds[1:]
        mid = piece_middles(a, b)
        there = ~np.isnan(self.offset(mid))
        return [(float(x), float(y)) for x, y, ok in zip(a, b, there) if ok]

    def is_flat(self, lo: float, hi: float) -> bool:
        """True when the face is one constant offset between ``lo`` and ``hi`` (m): no curved fault there."""
        for _, f in self.faults:
            if f.piecewise_flat:
                continue
            a, b = f.span()
            if b > lo and a < hi:
                return False
        return True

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
        """Largest |offset| (m) of the face (on its edges, vertices, exact points and samples)."""
        return self.largest_offset_at()[0]

    def largest_offset_at(self) -> tuple[float, float]:
        """Largest |offset| (m) of the face and a height (m) where it is reached."""
        if not self.faults:
            return 0.0, 0.0
        if self._face is not None:
            zz = np.concatenate([s.z0 + s.dz * np.arange(len(s.y)) for s in self._face.stretches] + [self._face.pz])
            vals = np.concatenate([s.y for s in self._face.stretches] + [self._face.py])
        else:
            z1 = np.concatenate([self._exact_heights()]
                                + [np.asarray(f.vertices(self.R / 4), dtype=float) for _, f in self.faults])
            zz = np.concatenate([z1, z1])
            vals = np.concatenate([self.offset(z1), self.offset(z1, left=True)])
        mag = np.where(np.isfinite(vals), np.abs(vals), -1.0)
        k = int(np.argmax(mag))
        return (float(mag[k]), float(zz[k])) if mag[k] >= 0 else (0.0, 0.0)

    def at(self, z: float) -> list[tuple[int, Fault]]:
        """The faults (index, fault) that offset the face at height ``z`` (m), or change it there."""
        zz = np.array([z])
        return [(i, f) for i, f in self.faults
                if np.nan_to_num(f.offset(zz)[0], nan=1.0) != 0.0 or np.nan_to_num(f.offset(zz, left=True)[0], nan=1.0)
                != 0.0 or z in f.breaks()]

    def jumps(self) -> list[tuple[float, float]]:
        """Each edge where the face jumps between two faces (not into a missing one): (height, jump) in m."""
        e = self.edges()
        lo, hi = self.offset(e, left=True), self.offset(e)
        ok = np.isfinite(lo) & np.isfinite(hi)
        return [(float(z), float(b - a)) for z, a, b, k in zip(e, lo, hi, ok) if k]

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

    def _exact_heights(self) -> np.ndarray:
        """Heights (m) the sampled face holds exactly: every break, every fault's ends and exact points."""
        pts = [np.asarray((*f.breaks(), *f.span()), dtype=float) for _, f in self.faults]
        pts += [np.asarray(f.exact_points(), dtype=float) for _, f in self.faults]
        return np.unique(np.concatenate(pts)) if pts else np.zeros(0)

    def _stretch(self, lo: float, hi: float, dz: float, kinks: np.ndarray, fine: list[tuple[float, float]],
                 steep: float = 1.0) -> Stretch:
        n = int(np.ceil((hi - lo) / dz)) + 1
        dz = (hi - lo) / (n - 1)
        zg = lo + dz * np.arange(n)
        y = self.offset(zg)
        # An edge or a kink in (zg[j - 1], zg[j + 1]]: samples j - 1 .. j + 1 are not one smooth face.
        edge = np.zeros(n, dtype=bool)
        k = np.searchsorted(zg, kinks, side="left")  # zg[k - 1] < kink <= zg[k]
        for j in np.concatenate([k - 1, k]):
            if 0 <= j < n:
                edge[j] = True
        # A face steeper than ``steep`` across three samples is not resolved by them (a short ramp).
        with np.errstate(invalid="ignore"):
            edge[1:-1] |= ~(np.abs(y[2:] - y[:-2]) <= 2.0 * dz * steep)
        # Where a finer stretch samples a fault, this one gives its plain samples only.
        for a, b in fine:
            edge[(zg >= a - dz) & (zg <= b + dz)] = True
        return Stretch(float(lo), float(dz), np.where(np.isnan(y), -np.inf, y), edge, self.R)

    def _sampled_face(self) -> SampledFace:
        """The face over the faulted stretch sampled every ``R / GRID_PER_RADIUS``, more finely over a fault
        whose shape turns faster (:meth:`Fault.feature_length`), and its exact points (edges: both limits)."""
        R = self.R
        dz = R / GRID_PER_RADIUS
        lo = min(f.span()[0] for _, f in self.faults) - 3.0 * R
        hi = max(f.span()[1] for _, f in self.faults) + 3.0 * R
        breaks = np.unique(np.array([b for _, f in self.faults for b in f.breaks()], dtype=float))
        plan = [(lo, hi, dz, None)]
        for i, f in self.faults:
            fl = f.feature_length()
            if fl is not None and fl / SAMPLES_PER_FEATURE < dz:
                a, b = f.span()
                plan.append((a, b, fl / SAMPLES_PER_FEATURE, (i, f)))
        base = int(np.ceil((hi - lo) / dz)) + 1
        if base > MAX_FACE_SAMPLES:
            (_, i0, f0), (_, i1, f1) = (min((f.span()[0], i, f) for i, f in self.faults),
                                        max((f.span()[1], i, f) for i, f in self.faults))
            limit = (MAX_FACE_SAMPLES - 1) * dz - 6 * R
            why = (f"the roller path is computed from face samples every R / {GRID_PER_RADIUS} = {dz * 1e3:.3g} mm, "
                   f"at most {MAX_FACE_SAMPLES:,} per guide")
            if i0 == i1:
                name = next(n for n in ("length", "end", "file") if hasattr(f0, n))
                raise value_error(f"{label_of(f0, i0)}: {type(f0).__name__}", name, getattr(f0, name),
                                  "m" if name != "file" else "",
                                  f"a fault at most {limit:.6g} m long ({why})")
            raise ParameterError(
                f"guide {self.side}: its faults span {hi - lo - 6 * R:.6g} m, from {label_of(f0, i0)} to "
                f"{label_of(f1, i1)}: allowed faults within {limit:.6g} m of one another on one guide ({why})")
        if base + sum(int(np.ceil((b - a) / d)) + 1 for a, b, d, _ in plan[1:]) > MAX_FACE_SAMPLES:
            i, f = min(plan[1:], key=lambda p: p[2])[3]
            raise f.resolution_error(i, MAX_FACE_SAMPLES - base, SAMPLES_PER_FEATURE)
        fine = [(a, b) for a, b, _, _ in plan[1:]]
        kinks = np.unique(np.array([k for _, f in self.faults for k in f.kinks()], dtype=float))
        stretches = (self._stretch(lo, hi, dz, kinks, fine),
                     *(self._stretch(a, b, d, kinks, [], np.inf) for a, b, d, _ in plan[1:]))
        zc = self._exact_heights()
        on = np.isin(zc, breaks)
        pz = np.concatenate([zc, zc[on]])
        side = np.concatenate([np.where(on, -1, 0), np.ones(int(on.sum()), dtype=int)])
        py = np.concatenate([np.where(on, self.offset(zc, left=True), self.offset(zc)), self.offset(zc[on])])
        order = np.lexsort((side, pz))
        return SampledFace(stretches, pz[order], py[order], side[order].astype(np.int8))

    def _grid_envelope(self, z: np.ndarray, within: tuple[float, float] | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Envelope and contact offset from the sampled face (:mod:`hoist_mj.model.faults.envelope`): no
        interpolation between query heights, so the kinks at arc ends stay sharp; the slope is the winning
        circle's (envelope theorem).  Beyond the sampled stretch the face is on its base line (0 below,
        ``final`` above)."""
        R = self.R
        flat = z.reshape(-1)
        lo, hi = within if within is not None else (-np.inf, np.inf)
        lo = np.broadcast_to(np.asarray(lo, float).reshape(-1) if np.ndim(lo) else np.asarray(lo, float), flat.shape)
        hi = np.broadcast_to(np.asarray(hi, float).reshape(-1) if np.ndim(hi) else np.asarray(hi, float), flat.shape)
        y = np.full(flat.shape, -np.inf)
        u = np.zeros(flat.shape)
        if self._face is None:  # no faults, or faults with closed forms only: a face of flat pieces
            face = self._flat_face()
        else:
            face = self._face
        base = face.stretches[0] if face.stretches else None
        if base is not None:
            inside = (flat >= base.z0 + R) & (flat <= base.z1 - R)
        else:
            inside = np.zeros(flat.shape, dtype=bool)
        if inside.any():
            yi, ui = face.contact(flat[inside], R, (lo[inside], hi[inside]))
            y[inside], u[inside] = yi, ui
        out = ~inside
        if out.any():
            zo = flat[out]
            mid = 0.5 * (base.z0 + base.z1) if base is not None else 0.0
            level = np.where(zo < mid, 0.0, self.final)
            whole = (zo - R > lo[out]) & (zo + R < hi[out])
            y[out] = np.where(whole, level, -np.inf)
        return y.reshape(z.shape), u.reshape(z.shape)

    def _flat_face(self) -> SampledFace:
        """The sampled face of a profile that needs none for its own envelope (steps and gaps: closed forms),
        for the envelope of one piece (built once, on first use)."""
        if self.faults:
            self._face = self._sampled_face()
            return self._face
        return SampledFace((), np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int8))


def piece_middles(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A height (m) inside each piece ``(lo, hi)``: the middle, or 1 m inside an open end."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi),
                        np.where(np.isfinite(hi), hi - 1.0, np.where(np.isfinite(lo), lo + 1.0, 0.0)))


@functools.lru_cache(maxsize=32)
def guide_profile(side: str, faults: tuple[tuple[int, Fault], ...], roller_radius: float) -> GuideProfile:
    """The :class:`GuideProfile` of one guide (cached: the grid of a long irregular guide takes a second)."""
    return GuideProfile(side, faults, roller_radius)
