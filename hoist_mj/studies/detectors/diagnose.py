"""The model-based detector: a dataset record through the project's ``diagnose`` (issue 17), in the detector schema.

A dataset record (a ``pandas.DataFrame`` of the record channels, with the
nominal plant in ``attrs["config"]``, :mod:`hoist_mj.studies.dataset.load`)
becomes a :class:`hoist_mj.model.record.Record` (:func:`record_from_frame`),
is checked as a record file is (:func:`hoist_mj.model.record.check_record`,
with the plant), and goes to :func:`hoist_mj.studies.diagnosis.diagnose` on
that nominal plant.  Nothing is fitted on ``train``: the diagnosis inverts the
model, it does not learn.  The dampers act as the record says: its current
columns when it has them, else no damper fitted (a dataset sample without
currents ran with controller ``none``).

Each :class:`hoist_mj.studies.diagnosis.FoundFault` becomes a fault of the
detector schema (:mod:`.base`): ``kind``, ``side`` (``"A"``, ``"B"``, or
``"A|B"`` for a record without strokes: the size is then guide A's reading),
``position``, the kind's size fields (``height``, ``width``, ``amplitude``,
``length``; m, signed as in ``[[faults]]``) and ``confidence``.

A record with a NaN or infinite cell, a column that is not numeric, or no
``position_m`` (the nominal plant's hoisting cycle is not the sample's) is
refused (``ParameterError`` naming the column, and the row): that is a broken
file, not a trip.  A record the diagnosis
cannot use at all -- one that travels less than the shoe
spacing, so no stretch of guide is passed by both shoe levels, or one of fewer
than three samples -- gives no faults, and the reason is kept in
:attr:`DiagnoseDetector.skipped` (the benchmark reports how many): a detector
that is blind there scores its misses, it does not stop the benchmark.
"""

from __future__ import annotations

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.record import ACC_BOTTOM, ACC_TOP, CURRENTS, POSITION, STROKES, TIME, UNITS, Record, check_record
from hoist_mj.studies.detectors.base import SIZE_KEYS


def record_from_frame(frame) -> Record:
    """A dataset record (DataFrame of record channels) as a :class:`Record`; strokes or currents only if all four."""
    cols = set(frame.columns)
    # position_m too: without it a diagnosis falls back on the plant's hoisting cycle, and the nominal plant's
    # cycle is not the sample's (its speed and start height were drawn), so every fault would be put elsewhere.
    missing = [c for c in (TIME, POSITION, ACC_TOP, ACC_BOTTOM) if c not in cols]
    sid = frame.attrs.get("sample_id", "?") if hasattr(frame, "attrs") else "?"
    source = f"sample {sid}"
    if missing:
        raise ParameterError(f"{source}: record column {missing[0]!r} is missing: a dataset record needs {TIME}, "
                             f"{POSITION}, {ACC_TOP}, {ACC_BOTTOM} (docs/record.md)")

    def col(name):
        try:
            v = np.asarray(frame[name].to_numpy(), dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"{source}: record column {name!r} is not numeric (dtype {frame[name].dtype}): "
                                 f"allowed numbers in {UNITS[name]}") from None
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise ParameterError(f"{source}: record column {name!r} is {v[bad[0]]} at row {bad[0]}: allowed finite "
                                 f"numbers in {UNITS[name]}")
        return v

    def group(names):
        return np.column_stack([col(c) for c in names]) if all(c in cols for c in names) else None

    return Record(time=col(TIME), acc_top=col(ACC_TOP), acc_bottom=col(ACC_BOTTOM),
                  position=col(POSITION), strokes=group(STROKES),
                  currents=group(CURRENTS), source=source)


def as_detector_faults(found) -> list[dict]:
    """``FoundFault`` objects as faults of the detector schema (:mod:`.base`)."""
    out = []
    for f in found:
        fault = {"kind": f.kind, "side": f.side, "position": float(f.position),
                 "confidence": float(min(max(f.confidence, 0.0), 1.0))}
        fault.update({k: float(v) for k, v in f.size.items() if k in SIZE_KEYS})
        out.append(fault)
    return out


class DiagnoseDetector:
    """The model-based diagnose of issue 17 (strokes, accelerations, the nominal plant; nothing learned)."""

    name = "diagnose"

    def __init__(self, use_strokes: bool = True):
        self.use_strokes = use_strokes
        #: ``(sample id, reason)`` of every record the diagnosis could not use (no faults reported for it).
        self.skipped: list[tuple] = []

    def __call__(self, frame) -> list[dict]:
        from hoist_mj.studies.diagnosis import diagnose

        config = frame.attrs.get("config") if hasattr(frame, "attrs") else None
        if config is None:
            raise ParameterError(f"sample {frame.attrs.get('sample_id', '?')}: the record has no attrs['config']: "
                                 "allowed a record from hoist_mj.studies.dataset.load (the nominal plant in attrs)")
        rec = record_from_frame(frame)
        try:
            check_record(rec, config.hoist, config.scenario, motion_given=False)
            diagnosis = diagnose(rec, config, dampers="none", use_strokes=self.use_strokes)
        except ParameterError as exc:  # the record cannot be diagnosed at all: blind here, nothing found
            self.skipped.append((frame.attrs.get("sample_id"), str(exc)))
            return []
        return as_detector_faults(diagnosis.faults)
