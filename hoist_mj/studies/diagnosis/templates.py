"""The shape each fault kind leaves on a roller's path, along the shaft, and the project's fault it stands for.

A template is a kind, a start ``position`` (m, the ``[[faults]]`` convention),
a ``length`` (m; 0 for a step) and a signed size (m, into the rollers).  Its
path is what a roller centre of radius ``R`` follows over that face:

* ``step``: the closed-form envelope (:meth:`hoist_mj.model.faults.Step.exact_envelope`),
  an arc of ``sqrt(2 R |h|)`` at the edge;
* ``bump`` (``h sin^2(pi s / L)``), ``bend`` (``A sin(pi s / L)``), ``ramp``
  (linear over ``L``): the roller-centre envelope of the smooth face, exactly
  (:func:`smooth_envelope`: the centre sits ``R`` along the face's normal from
  the contact point, which lies up-slope of the centre, so on a slope ``f'`` the
  path stands ``~ R f'^2 / 2`` above the face: 0.3 mm on a ramp of 20 mm over
  0.3 m), with the circle over each kink (a bend's ends, a ramp's); a bump
  sharper than the roller (curvature radius ``L^2 / (2 pi^2 |h|)`` below ``2 R``)
  through the envelope of its face computed on a 1 mm grid instead (a short
  high crest is wider under the roller, a short dent shallower).

Open joints (``gap``) are found from the accelerations (:mod:`hoist_mj.studies.diagnosis.gaps`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from hoist_mj.model.faults import Bend, Bump, Gap, Ramp, Step

#: The kinds fitted to the profiles, and the one found from the accelerations.
SHAPE_KINDS = ("step", "ramp", "bump", "bend")
KINDS = (*SHAPE_KINDS, "gap")
#: The size field of each kind in the project's fault schema (``length`` where the kind has one).
SIZE_FIELD = {"step": "height", "ramp": "height", "bump": "height", "bend": "amplitude", "gap": "width"}
HAS_LENGTH = {"step": False, "ramp": True, "bump": True, "bend": True, "gap": False}
#: Grid (m) of the bump's roller envelope (error ~ grid^2 / (8 R) plus the interpolation between points).
ENVELOPE_GRID = 0.001


@dataclass(frozen=True)
class Template:
    """A fault shape: ``kind``, ``position`` (m), ``length`` (m), ``size`` (m, signed; a gap's width)."""

    kind: str
    position: float
    length: float
    size: float

    @property
    def end(self) -> float:
        return self.position + (self.length if HAS_LENGTH[self.kind] else (self.size if self.kind == "gap" else 0.0))

    @property
    def final(self) -> float:
        """Offset (m) the face keeps above the fault (a step's or a ramp's height, else 0)."""
        return self.size if self.kind in ("step", "ramp") else 0.0

    def fault(self, side: str):
        """The project's fault (``hoist_mj.model.faults``) on guide ``side``."""
        k, p, L, h = self.kind, float(self.position), float(self.length), float(self.size)
        if k == "step":
            return Step(side=side, position=p, height=h)
        if k == "ramp":
            return Ramp(side=side, position=p, height=h, length=L)
        if k == "bump":
            return Bump(side=side, position=p, height=h, length=L)
        if k == "bend":
            return Bend(side=side, position=p, amplitude=h, length=L)
        return Gap(side=side, position=p, width=h)


def path(t: Template, z: np.ndarray, R: float) -> np.ndarray:
    """Roller-centre path (m, into the rollers) over template ``t`` at heights ``z`` (m)."""
    z = np.asarray(z, dtype=float)
    k, p, L, h = t.kind, t.position, t.length, t.size
    if k == "step":
        if h == 0.0:
            return np.zeros_like(z)
        return Step(height=h, position=p).exact_envelope(z, R)[0]
    if k == "gap":
        return Gap(width=h, position=p).exact_envelope(z, R)[0]
    if h == 0.0:
        return np.zeros_like(z)
    if k != "bump" or L * L / (2.0 * math.pi**2 * abs(h)) > 2.0 * R:
        return smooth_envelope(k, p, L, h, z, R)
    # A crest (or dent) sharper than the roller: its envelope on a grid.
    zg = np.arange(p - 1.5 * R, p + L + 1.5 * R + ENVELOPE_GRID, ENVELOPE_GRID)
    sg = (zg - p) / L
    fg = np.where((sg > 0) & (sg < 1), h * np.sin(np.pi * np.clip(sg, 0.0, 1.0)) ** 2, 0.0)
    return np.interp(z, zg, envelope_on_grid(fg, ENVELOPE_GRID, R), left=0.0, right=0.0)


#: Spacing (m) of the contact points the smooth envelope is traced from (the chord between two traced points
#: departs from the path by ~TRACE_GRID^2 / (8 rho): under 2 um for a face bending at rho >= 2 m).
TRACE_GRID = 0.005


def _face(kind: str, s: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """A kind's face and its slope per unit ``s`` (the normalised position along the fault, 0 to 1)."""
    if kind == "ramp":
        return h * s, np.full(s.shape, h)
    if kind == "bend":
        return h * np.sin(np.pi * s), h * np.pi * np.cos(np.pi * s)
    return h * np.sin(np.pi * s) ** 2, h * np.pi * np.sin(2.0 * np.pi * s)


@functools.lru_cache(maxsize=4096)
def _trace(kind: str, L: float, h: float, R: float) -> tuple[np.ndarray, np.ndarray]:
    """The roller centre's path traced over a smooth face: heights relative to the start (m) and path (m)."""
    n = max(int(math.ceil(L / TRACE_GRID)), 8) + 1
    s = np.linspace(0.0, 1.0, n)
    f, df = _face(kind, s, h)
    a = np.arctan(df / L)
    return L * s - R * np.sin(a), f - R * (1.0 - np.cos(a))


def smooth_envelope(kind: str, p: float, L: float, h: float, z: np.ndarray, R: float) -> np.ndarray:
    """Roller-centre path (m) over a bump, bend or ramp from ``p`` over ``L`` (m) of size ``h`` (m), at ``z``.

    The face is traced at contact points ``zc`` (every ``TRACE_GRID``, cached per shape: a fit that moves a
    template shifts the same trace): a roller touching there has its
    centre ``R`` along the normal, at ``z = zc - R sin(a)``, path ``f(zc) - R (1 - cos(a))``, ``tan(a) = f'``
    (exact wherever the face bends more gently than the roller: its curvature radius above ``R``).  Each
    kink (a bend's and a ramp's two ends) adds the circle over its corner; the path is the highest of
    these at every height, as the envelope's definition says (``hoist_mj.model.faults.base``)."""
    z = np.asarray(z, dtype=float)
    final = h if kind == "ramp" else 0.0
    rel, ys = _trace(kind, float(L), float(h), float(R))
    zs = p + rel
    # The flat lines either side (their contact points straight under the centre), the traced middle ...
    out = np.full(z.shape, -np.inf)
    out[z <= p] = 0.0
    out[z >= p + L] = np.maximum(out[z >= p + L], final)
    middle = (z >= zs[0]) & (z <= zs[-1])
    out[middle] = np.maximum(out[middle], np.interp(z[middle], zs, ys))
    if kind != "bump":  # ... and the circles over the corners (a bump joins its lines smoothly)
        for zk, yk in ((p, 0.0), (p + L, final)):
            near = np.abs(z - zk) < R
            out[near] = np.maximum(out[near], yk - R + np.sqrt(R * R - (z[near] - zk) ** 2))
    return out


def envelope_on_grid(face: np.ndarray, dz: float, R: float) -> np.ndarray:
    """Roller-centre envelope (m) of a face sampled every ``dz`` (m): the highest circle of radius ``R``
    over the face points within ``R`` (``hoist_mj.model.faults.base``), at each grid point."""
    K = int(R / dz)
    n = len(face)
    padded = np.concatenate([np.full(K, face[0]), face, np.full(K, face[-1])])
    best = np.full(n, -np.inf)
    for j in range(-K, K + 1):
        lift = R - math.sqrt(max(R * R - (j * dz) ** 2, 0.0))
        np.maximum(best, padded[K + j:K + j + n] - lift, out=best)
    return best


def initial_lengths(kind: str) -> tuple[float, ...]:
    """Starting lengths (m) tried for a kind's fit (the step has none)."""
    return {"step": (0.0,), "ramp": (0.5, 1.5), "bump": (0.3, 0.7), "bend": (1.5, 4.0), "gap": (0.0,)}[kind]
