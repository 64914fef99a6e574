"""What every guide-fault kind provides: its face offset, its span, its breaks and vertices, its checks.

A fault is a frozen dataclass (SI units in every field's metadata).  Its face
offset is measured *into* the rollers of its guide (``side`` "A" or "B"), in
metres, as a function of the height ``z`` up the shaft (m).  Below its span the
offset is 0; above it, ``final`` (a step or a ramp leaves the face displaced).
``nan`` marks heights where the face is missing (an open joint).

The roller-centre envelope of a roller of radius ``R`` rolling on a face is the
upper envelope ``y(z) = max over |z' - z| < R of offset(z') - R + sqrt(R^2 - (z - z')^2)``
(a roller touches the face where that maximum is reached).  Kinds with a closed
form (a step, an open joint) give it in :meth:`Fault.exact_envelope`; for every
other face :mod:`hoist_mj.model.faults.profile` computes it from a fine sampling.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.fields import validate_numbers, value_error

SIDES = ("A", "B")


@dataclass(frozen=True)
class Fault:
    """Base of every fault kind: the guide it is on.  Subclasses add their own fields (SI)."""

    #: The TOML ``kind`` name (set by each subclass).
    kind: ClassVar[str] = ""
    #: True when the offset is piecewise constant (boxes build it exactly).
    piecewise_flat: ClassVar[bool] = False
    #: True for a fault spread along a stretch of guide (irregularity, a survey), not a local one.
    distributed: ClassVar[bool] = False
    #: The field that says where the fault starts (for messages).
    start_field: ClassVar[str] = "position"

    side: str = field(default="A", metadata={"unit": "-", "doc": "guide carrying the fault, 'A' or 'B'"})

    def __post_init__(self) -> None:
        label = self.label()
        validate_numbers(self, label)
        if self.side not in SIDES:
            raise value_error(label, "side", self.side, "", f"one of {SIDES}")
        self._check()

    # -- to be provided by each kind -----------------------------------
    def _check(self) -> None:
        """Kind-specific checks of the fields alone (raise ``value_error``)."""

    def span(self) -> tuple[float, float]:
        """Heights (m) between which the offset differs from 0 below / ``final`` above."""
        raise NotImplementedError

    @property
    def final(self) -> float:
        """Offset (m) above the span: 0 unless the fault displaces the rest of the guide."""
        return 0.0

    def offset(self, z: np.ndarray, left: bool = False) -> np.ndarray:
        """Face offset into the rollers (m) at heights ``z`` (m); ``nan`` where the face is missing.

        Right-continuous at a break; ``left=True`` gives the limit from below.
        """
        raise NotImplementedError

    def breaks(self) -> tuple[float, ...]:
        """Heights (m) where the offset jumps (a face edge)."""
        return ()

    def vertices(self, segment_length: float) -> np.ndarray:
        """Heights (m) of the polyline that builds the face, at most ``segment_length`` apart
        where the face is curved (the ends of the span included)."""
        a, b = self.span()
        return np.array([a, b])

    def exact_points(self) -> tuple[float, ...]:
        """Heights (m) where the face must be sampled exactly, besides its breaks and the ends of its span
        (a bump's crest: a roller over a short bump touches little else)."""
        return ()

    def kinks(self) -> tuple[float, ...]:
        """Heights (m) where the face's slope may jump (its breaks and the ends of its span, and any corner
        of a face of straight pieces): the sampled face does not interpolate across them."""
        return (*self.breaks(), *self.span())

    def feature_length(self) -> float | None:
        """Length (m) along the shaft over which the face's shape turns by one radian (a bump of length
        ``L``: ``L / (2 pi)``), or ``None`` for a face of straight pieces: how finely it must be sampled."""
        return None

    #: Fewest control ticks the roller-path event of this kind (:meth:`event_length`) must last for the
    #: co-simulation to resolve it (measured per kind: :mod:`hoist_mj.sim.resolution`).
    event_ticks: ClassVar[float] = 2.0

    def event_length(self, R: float) -> float | None:
        """Length (m) along the shaft of the roller-centre event this fault makes for rollers of radius
        ``R`` (a step: the arc over its edge; a bump: its path above half its height), or ``None``."""
        return None

    def peak_offset(self) -> float | None:
        """Largest |offset| (m) of the face this fault alone makes, or ``None`` if only the face knows it."""
        return None

    def resolution_error(self, index: int | None, max_samples: int, per_feature: int) -> ParameterError:
        """The refusal of a fault whose face needs more than ``max_samples`` samples (``per_feature`` per
        :meth:`feature_length`)."""
        a, b = self.span()
        return ParameterError(f"{label_of(self, index)}: its face over {b - a:g} m needs more than "
                              f"{max_samples:,} samples ({per_feature} per {self.feature_length():g} m)")

    def exact_envelope(self, z: np.ndarray, R: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Closed-form roller-centre path and its slope, or ``None`` (then it is computed on a grid)."""
        return None

    @property
    def encounters(self) -> float:
        """How many separate disturbances a roller meets on this fault (1 for a local fault): scales
        the energy the fault can inject, for the runaway check."""
        return 1.0

    def check_with(self, hoist) -> None:
        """Checks that need the hoist (roller radius, shoe travel): raise ``value_error``."""

    # -- shared ---------------------------------------------------------
    @classmethod
    def field_names(cls) -> list[str]:
        import dataclasses
        return [f.name for f in dataclasses.fields(cls)]

    def label(self) -> str:
        return f"{type(self).__name__}"

    def as_table(self) -> dict:
        """The TOML table of this fault (``kind`` first)."""
        import dataclasses
        return {"kind": self.kind, **{f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                                      if f.metadata.get("toml", True)}}


def circle_drop(d: np.ndarray, R: float) -> np.ndarray:
    """``R - sqrt(R^2 - d^2)`` (m): how far a roller centre sits below a face point ``d`` away along z."""
    return R - np.sqrt(np.clip(R * R - d * d, 0.0, None))


def label_of(fault: Fault, index: int | None) -> str:
    """``faults[i] (kind)`` for messages."""
    return f"faults[{index}] ({fault.kind})" if index is not None else f"{fault.kind} fault"
