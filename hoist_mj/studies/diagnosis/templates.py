"""The shape each fault kind leaves on a roller's path, along the shaft, and the project's fault it stands for.

A template is a kind, a start ``position`` (m, the ``[[faults]]`` convention),
a ``length`` (m; 0 for a step) and a signed size (m, into the rollers).  Its
path is what a roller centre of radius ``R`` follows over that face:

* ``step``: the closed-form envelope (:meth:`hoist_mj.model.faults.Step.exact_envelope`),
  an arc of ``sqrt(2 R |h|)`` at the edge;
* ``bump`` (``h sin^2(pi s / L)``): the face itself where its curvature radius
  ``L^2 / (2 pi^2 |h|)`` exceeds ``2 R``, else the roller's envelope computed on a
  2 mm grid (a short high crest is wider under the roller, a short dent shallower);
* ``bend`` (``A sin(pi s / L)``) and ``ramp`` (linear over ``L``): the face
  itself.  The roller rounds their end kinks over ``R * slope`` (9 mm for the
  steepest drawn) and by ``R slope^2 / 8`` (< 0.1 mm), below the 4 ms
  smoothing of every channel.

Open joints (``gap``) are found from the accelerations (:mod:`hoist_mj.studies.diagnosis.gaps`).
"""

from __future__ import annotations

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
#: Grid (m) of the bump's roller envelope.
ENVELOPE_GRID = 0.002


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
    s = (z - p) / L
    if k == "ramp":
        return h * np.clip(s, 0.0, 1.0)
    inside = (s > 0.0) & (s < 1.0)
    if k == "bend":
        return np.where(inside, h * np.sin(np.pi * np.clip(s, 0.0, 1.0)), 0.0)
    face = np.where(inside, h * np.sin(np.pi * np.clip(s, 0.0, 1.0)) ** 2, 0.0)
    if h == 0.0 or L * L / (2.0 * math.pi**2 * abs(h)) > 2.0 * R:
        return face
    # A crest (or dent) sharper than the roller: its envelope on a grid.
    zg = np.arange(p - 1.5 * R, p + L + 1.5 * R + ENVELOPE_GRID, ENVELOPE_GRID)
    sg = (zg - p) / L
    fg = np.where((sg > 0) & (sg < 1), h * np.sin(np.pi * np.clip(sg, 0.0, 1.0)) ** 2, 0.0)
    return np.interp(z, zg, envelope_on_grid(fg, ENVELOPE_GRID, R), left=0.0, right=0.0)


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
