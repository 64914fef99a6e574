"""Local guide faults: step (dislocation), bump (embossment), gap (open joint), bend, ramp.

The names of rigid-guide faults follow the conveyance fault-diagnosis
literature (local embossment, joint dislocation, clearance at a joint); the
bend is a bow of the guide between two buntons from shaft deformation.  All
offsets are into the rollers of ``side`` (m), ``position`` is where the fault
starts, in metres up the shaft.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoist_mj.model.faults.base import Fault, circle_drop
from hoist_mj.model.fields import param, value_error


def _arc(h: float, R: float) -> float:
    """Length (m) along the shaft of a roller centre's arc over an edge of height ``h`` (m)."""
    return math.sqrt(max(2.0 * R * abs(h) - h * h, 0.0))


def _crest(width: float, h: float, R: float) -> float:
    """Length (m) of a roller path above half its height ``h`` over a crest of that ``width`` at half height:
    the face's own, or, where the roller cannot reach into its flanks, the arc of radius R about its tip."""
    return max(width, 2.0 * math.sqrt(R * h)) if h > 0 else width


def _limit_travel(fault: Fault, name: str, value: float, hoist) -> None:
    if abs(value) >= hoist.shoe_travel:
        raise value_error(fault.label(), name, value, "m",
                          f"|{name}| < shoe_travel ({hoist.shoe_travel:g} m): the shoe would hit its end stop")


@dataclass(frozen=True)
class Step(Fault):
    """A joint dislocation: above ``position`` the face is offset by ``height``.

    A roller of radius ``R`` cannot follow the sharp edge: its centre follows a
    circular arc over the edge, over ``sqrt(2 R |h| - h^2)`` of height (below the
    edge for a step into the roller, above it for a step away).
    """

    kind = "step"
    piecewise_flat = True

    height: float = param(0.02, "m", "step height, signed: > 0 pushes the face into the rollers", "any")
    position: float = param(8.5, "m", "height along the shaft of the step edge", "any")

    def span(self) -> tuple[float, float]:
        return self.position, self.position

    @property
    def final(self) -> float:
        return self.height

    def offset(self, z, left=False):
        z = np.asarray(z, dtype=float)
        above = z > self.position if left else z >= self.position
        return np.where(above, self.height, 0.0)

    def breaks(self):
        return (self.position,)

    def envelope_extent(self, R: float) -> tuple[float, float]:
        """Heights (m) of the roller centre where its path leaves and rejoins a flat face."""
        h = self.height
        span = math.sqrt(max(2.0 * R * abs(h) - h * h, 0.0))
        if h >= 0:
            return self.position - span, self.position
        return self.position, self.position + span

    def exact_envelope(self, z, R):
        z = np.asarray(z, dtype=float)
        h, zf = self.height, self.position
        y = np.zeros_like(z)
        slope = np.zeros_like(z)
        z0, z1 = self.envelope_extent(R)
        arc = (z > z0) & (z < z1)
        if h >= 0:
            d = zf - z[arc]  # edge above the centre
            root = np.sqrt(R * R - d * d)
            y[arc] = h - R + root
            slope[arc] = d / root
            y[z >= z1] = h
        else:
            d = z[arc] - zf  # edge below the centre
            root = np.sqrt(R * R - d * d)
            y[arc] = root - R
            slope[arc] = -d / root
            y[z >= z1] = h
        return y, slope

    def event_length(self, R):
        return _arc(self.height, R)

    def peak_offset(self):
        return abs(self.height)

    def check_with(self, hoist) -> None:
        if abs(self.height) >= hoist.roller_radius:
            raise value_error(self.label(), "height", self.height, "m",
                              f"|height| < roller_radius ({hoist.roller_radius:g} m): a taller step "
                              "cannot be rolled over")
        _limit_travel(self, "height", self.height, hoist)


class _OverLength(Fault):
    """A fault shaped along ``length`` from ``position``: its span, and where a height falls along it."""

    def span(self):
        return self.position, self.position + self.length

    def _along(self, z) -> np.ndarray:
        """``(z - position) / length``: 0 at the start, 1 at the end (-)."""
        return (np.asarray(z, dtype=float) - self.position) / self.length


class _CurvedOverLength(_OverLength):
    """A curved face along ``length``: its polyline has chords at most ``segment_length`` long."""

    def vertices(self, segment_length):
        a, b = self.span()
        # At least 8 chords, so that a fault shorter than the chord length still shows its shape.
        return np.linspace(a, b, max(9, math.ceil(self.length / segment_length) + 1))

    def exact_points(self):
        return (self.position + 0.5 * self.length,)  # the crest


@dataclass(frozen=True)
class Bump(_CurvedOverLength):
    """A local embossment: ``height * sin^2(pi s / length)`` over ``0 <= s <= length`` from ``position``.

    Smooth (zero slope at both ends) and back to the line; ``height < 0`` is a dent.
    """

    kind = "bump"

    height: float = param(0.01, "m", "peak offset, signed: > 0 pushes the face into the rollers", "any")
    length: float = param(0.5, "m", "length along the shaft")
    position: float = param(8.5, "m", "height along the shaft where the bump starts", "any")

    def offset(self, z, left=False):
        s = self._along(z)
        inside = (s > 0) & (s < 1)
        return np.where(inside, self.height * np.sin(np.pi * np.clip(s, 0, 1)) ** 2, 0.0)

    def feature_length(self):
        return self.length / (2.0 * math.pi)  # sin^2 = (1 - cos(2 pi s / length)) / 2

    def peak_offset(self):
        return abs(self.height)

    #: A bump's event is its crest (measured: 3.3 ticks of it read 7-13 % off, 6 ticks within 2 %).
    event_ticks = 4.0

    def event_length(self, R):
        return _crest(0.5 * self.length, self.height, R)

    def check_with(self, hoist) -> None:
        _limit_travel(self, "height", self.height, hoist)


@dataclass(frozen=True)
class Gap(Fault):
    """An open joint: the face is missing from ``position`` to ``position + width``.

    The roller spans it: its centre dips between the two edges, by
    ``R - sqrt(R^2 - (width/2)^2)`` at the middle, so ``width < 2 R``.
    """

    kind = "gap"
    piecewise_flat = True

    width: float = param(0.02, "m", "length of the open joint along the shaft")
    position: float = param(8.5, "m", "height along the shaft where the gap starts", "any")

    def span(self):
        return self.position, self.position + self.width

    def offset(self, z, left=False):
        z = np.asarray(z, dtype=float)
        a, b = self.span()
        missing = (z > a) & (z <= b) if left else (z >= a) & (z < b)
        return np.where(missing, np.nan, 0.0)

    def breaks(self):
        return self.span()

    def envelope_extent(self, R: float) -> tuple[float, float]:
        return self.span()

    def exact_envelope(self, z, R):
        z = np.asarray(z, dtype=float)
        a, b = self.span()
        y = np.zeros_like(z)
        slope = np.zeros_like(z)
        inside = (z > a) & (z < b)
        da, db = z[inside] - a, b - z[inside]
        ya = np.where(da < R, -circle_drop(da, R), -np.inf)
        yb = np.where(db < R, -circle_drop(db, R), -np.inf)
        use_a = ya >= yb
        y[inside] = np.where(use_a, ya, yb)
        ra = np.sqrt(np.clip(R * R - da * da, 1e-300, None))
        rb = np.sqrt(np.clip(R * R - db * db, 1e-300, None))
        slope[inside] = np.where(use_a, -da / ra, db / rb)
        return y, slope

    def event_length(self, R):
        return self.width

    def peak_offset(self):
        return None  # the face is missing: the roller's dip depends on its radius

    def check_with(self, hoist) -> None:
        if self.width >= 2.0 * hoist.roller_radius:
            raise value_error(self.label(), "width", self.width, "m",
                              f"< 2 * roller_radius ({2 * hoist.roller_radius:g} m): a wider gap "
                              "swallows the roller")


@dataclass(frozen=True)
class Bend(_CurvedOverLength):
    """A bow of the guide between two buntons: ``amplitude * sin(pi s / length)`` over ``0 <= s <= length``.

    The guide kinks at both ends (slope ``pi * amplitude / length``), where it is held.
    """

    kind = "bend"

    amplitude: float = param(0.005, "m", "largest offset, signed: > 0 bows the face into the rollers", "any")
    length: float = param(5.0, "m", "length along the shaft (bunton to bunton)")
    position: float = param(8.5, "m", "height along the shaft where the bend starts", "any")

    def offset(self, z, left=False):
        s = self._along(z)
        inside = (s > 0) & (s < 1)
        return np.where(inside, self.amplitude * np.sin(np.pi * np.clip(s, 0, 1)), 0.0)

    def feature_length(self):
        return self.length / math.pi

    def peak_offset(self):
        return abs(self.amplitude)

    event_ticks = 4.0

    def event_length(self, R):
        return _crest(2.0 * self.length / 3.0, self.amplitude, R)  # sin >= 1/2 over the middle two thirds

    def check_with(self, hoist) -> None:
        _limit_travel(self, "amplitude", self.amplitude, hoist)


@dataclass(frozen=True)
class Ramp(_OverLength):
    """An inclined section: linear from 0 to ``height`` over ``length`` from ``position``, then stays."""

    kind = "ramp"

    height: float = param(0.01, "m", "offset reached at the top, signed: > 0 into the rollers", "any")
    length: float = param(1.0, "m", "length of the incline along the shaft")
    position: float = param(8.5, "m", "height along the shaft where the ramp starts", "any")

    @property
    def final(self) -> float:
        return self.height

    def offset(self, z, left=False):
        s = self._along(z)
        return self.height * np.clip(s, 0.0, 1.0)

    def event_length(self, R):
        return max(self.length, _arc(self.height, R))  # a short ramp is a step

    def peak_offset(self):
        return abs(self.height)

    def check_with(self, hoist) -> None:
        _limit_travel(self, "height", self.height, hoist)
