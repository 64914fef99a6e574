"""Guide faults: the kinds (registered here, and only here), TOML tables to faults, each guide's profile.

A new kind is one class (a :class:`~hoist_mj.model.faults.base.Fault`
subclass with its fields, ``offset``, ``span`` and checks, in its own module)
and one line in :data:`KINDS`.  Everything else -- both models' excitation, the
prototype's guide faces, the metrics' windows, the TOML reader -- goes through
:class:`~hoist_mj.model.faults.profile.GuideProfile`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from hoist_mj.errors import ParameterError, UserError
from hoist_mj.model.faults.base import SIDES, Fault, label_of
from hoist_mj.model.faults.measured import MeasuredProfile
from hoist_mj.model.faults.profile import Chords, GuideProfile, guide_profile
from hoist_mj.model.faults.random_profile import RandomIrregularity
from hoist_mj.model.faults.shapes import Bend, Bump, Gap, Ramp, Step

#: Every fault kind, by its TOML ``kind`` name.
KINDS: dict[str, type[Fault]] = {cls.kind: cls for cls in (Step, Bump, Gap, Bend, Ramp, RandomIrregularity,
                                                          MeasuredProfile)}

__all__ = [
    "KINDS",
    "SIDES",
    "Bend",
    "Bump",
    "Chords",
    "Fault",
    "Gap",
    "GuideProfile",
    "MeasuredProfile",
    "Ramp",
    "RandomIrregularity",
    "Step",
    "fault_from_table",
    "fault_to_table",
    "field_type",
    "guide_profile",
    "profiles",
]


def fault_from_table(table: dict, where: str, base_dir: str | Path | None = None) -> Fault:
    """A fault from its TOML table (``kind`` defaults to ``"step"``); ``where`` names it in messages.

    ``base_dir`` is the folder relative file names are read from (the TOML file's).
    """
    table = dict(table)
    kind = table.pop("kind", "step")
    if kind not in KINDS:
        raise ParameterError(f"{where}.kind = {kind!r} is invalid: allowed one of {tuple(KINDS)}")
    cls = KINDS[kind]
    fields = {f.name: f for f in dataclasses.fields(cls) if f.metadata.get("toml", True)}
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise ParameterError(f"unknown key(s) {', '.join(map(repr, unknown))} in {where} (kind {kind!r}); "
                             f"allowed: kind, {', '.join(sorted(fields))}")
    try:
        if cls is MeasuredProfile:
            if "file" not in table:
                raise ParameterError(f"{where}.file is missing: allowed a CSV file position_m,offset_m")
            return MeasuredProfile.from_file(table["file"], side=table.get("side", "A"), base_dir=base_dir)
        kwargs = {}
        for key, value in table.items():
            default = fields[key].default
            # TOML writes 9 for 9.0: accept ints where floats are expected.
            if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            kwargs[key] = value
        return cls(**kwargs)
    except UserError as exc:  # a bad value, or the file it names
        raise type(exc)(f"{where}: {exc}") from None


def fault_to_table(fault: Fault) -> dict:
    """The TOML table of ``fault`` (``kind`` first; a profile's file as its resolved path)."""
    return fault.as_table()


def field_type(name: str) -> type | None:
    """Type of the default of field ``name`` in any kind (for normalising override values), or None."""
    for cls in KINDS.values():
        for f in dataclasses.fields(cls):
            if f.name == name and f.default is not dataclasses.MISSING:
                return type(f.default)
    return None


def profiles(faults: tuple[Fault, ...], roller_radius: float) -> dict[str, GuideProfile]:
    """The profile of each guide, ``{"A": ..., "B": ...}``, carrying its faults (indexed as in ``faults``)."""
    return {side: guide_profile(side, tuple((i, f) for i, f in enumerate(faults) if f.side == side),
                                float(roller_radius)) for side in SIDES}


def describe(fault: Fault, index: int | None = None) -> str:
    """A one-line description for messages and figure legends."""
    a, b = fault.span()
    where = f"{a:g} m" if a == b else f"{a:g}-{b:g} m"
    return f"{label_of(fault, index)} on guide {fault.side} at {where}"
