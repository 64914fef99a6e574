"""What a diagnosis returns: the faults found (the project's own schema), the profiles, the plant's scale.

A detector, the project's own or a user's, is a callable from a
:class:`hoist_mj.model.record.Record` to a list of :class:`FoundFault`
(docs/diagnosis.md, "Your own detector").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hoist_mj.studies.diagnosis.templates import HAS_LENGTH, SIZE_FIELD, Template

#: Sides a found fault can have: a guide, or ``"A|B"`` when the record cannot tell (no strokes).
FOUND_SIDES = ("A", "B", "A|B")


@dataclass(frozen=True)
class FoundFault:
    """One fault found in a record.

    ``kind`` and the size fields follow the ``[[faults]]`` schema (SI: m); ``side`` is ``"A"``,
    ``"B"`` or ``"A|B"`` (accelerations only: the reading is given for guide A, and ``equivalent``
    names the same record's reading on guide B, e.g. a bump of +5 mm on A is a dent of -5 mm on B).
    ``confidence`` in [0, 1] (detection x kind x side); ``peak_acc`` (m/s^2) the container's peak
    lateral acceleration this fault alone causes without control at the speed it was passed, and
    ``band`` its survey band (acceptable, poor, critical).
    """

    kind: str
    side: str
    position: float
    size: dict
    confidence: float = 1.0
    equivalent: str = ""
    peak_acc: float = float("nan")
    band: str = ""
    details: dict = field(default_factory=dict)

    @property
    def template(self) -> Template:
        main = self.size[SIZE_FIELD[self.kind]]
        return Template(self.kind, self.position, self.size.get("length", 0.0), main)

    @property
    def main_size(self) -> float:
        """The kind's size field (m): a height, an amplitude or a gap's width."""
        return float(self.size[SIZE_FIELD[self.kind]])

    def fault(self):
        """The project's fault (``hoist_mj.model.faults``); ``"A|B"`` gives the reading on guide A."""
        return self.template.fault("A" if self.side == "A|B" else self.side)

    def as_dict(self) -> dict:
        out = {"kind": self.kind, "side": self.side, "position_m": self.position,
               **{f"{k}_m": v for k, v in self.size.items()}, "confidence": self.confidence,
               "peak_acc_m_s2": self.peak_acc, "band": self.band}
        if self.equivalent:
            out["equivalent"] = self.equivalent
        if self.details:
            out["details"] = self.details
        return out


def found_from_template(t: Template, side: str, confidence: float, details: dict | None = None) -> FoundFault:
    size = {SIZE_FIELD[t.kind]: float(t.size)}
    if HAS_LENGTH[t.kind]:
        size["length"] = float(t.length)
    equivalent = ""
    if side == "A|B" and t.kind != "gap":
        equivalent = f"or a {t.kind} of {-t.size * 1e3:+.2f} mm on guide B"
    return FoundFault(t.kind, side, float(t.position), size, float(confidence), equivalent,
                      details=details or {})


#: The detector interface: a record in, the faults out.
Detector = Callable[..., list[FoundFault]]


@dataclass
class Diagnosis:
    """Everything ``diagnose`` found in one record (SI)."""

    faults: list[FoundFault]
    #: ``position_m`` and per guide / the centreline: estimated profiles (m) and their 1-sigma band.
    profile: dict[str, np.ndarray]
    #: Irregularity RMS (m) per ``bin_m`` of shaft, after the faults, per guide (or the centreline).
    irregularity: dict
    #: The plant's scale read from the record (``hoist_mj.studies.diagnosis.scale``) and what it means.
    scale: dict
    has_strokes: bool
    stretch: tuple[float, float]
    noise: dict
    warnings: list[str] = field(default_factory=list)
