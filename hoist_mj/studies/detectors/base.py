"""What a fault detector is, how its answers are checked, and the registry the benchmark reads.

A **detector** is a Python callable from a record to a list of faults::

    def my_detector(record: pandas.DataFrame) -> list[dict]:
        ...
        return [{"kind": "step", "side": "A", "position": 123.4, "height": 0.008, "confidence": 0.9}]

* ``record``: the record channels of issue 17's format as columns
  (``time_s``, ``position_m``, ``acc_top_m_s2``, ``acc_bottom_m_s2``,
  ``stroke_1_m`` ... ``stroke_4_m``, ``current_1_A`` ... ``current_4_A``; SI,
  float64), with ``record.attrs["config"]`` the nominal plant
  (:mod:`hoist_mj.studies.dataset.load`) and ``record.attrs["sample_id"]``;
* each fault: a dict in the project's ``[[faults]]`` schema: ``kind`` (one of
  ``step``, ``bump``, ``gap``, ``bend``, ``ramp``), ``side`` (``"A"``, ``"B"``,
  or ``"A|B"`` when the detector cannot tell), ``position`` (m, where the
  fault starts, as in ``[[faults]]``), the kind's size fields if the detector
  estimates them (``height``; ``width`` for a gap; ``amplitude`` for a bend;
  ``length``; m, signed as in the fault schema), and optionally
  ``confidence`` (0-1).  Unknown keys are refused, so a typo does not pass as
  a missing estimate.

A detector that learns from data also has ``fit(samples)``, called once with
an iterable of ``(record, labels)`` of the ``train`` split (labels: the true
faults, dicts with ``kind``, ``side``, ``position``, ``end``, the size fields
and ``size``, the kind's main size).

Registry.  :data:`REGISTRY` maps a name to a factory (no arguments) of a
detector; the benchmark runs every registered one.  :func:`register` adds
yours (a callable or a factory), the command line's ``--detector
module:attribute`` does the same from a file or module (a class there is a
factory too: made once, with no arguments).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import Any

import numpy as np

from hoist_mj.errors import ParameterError, UserError
from hoist_mj.studies.dataset.spec import FAULT_KINDS

SIDES_OUT = ("A", "B", "A|B")
SIZE_KEYS = ("height", "length", "width", "amplitude")
ALLOWED_KEYS = {"kind", "side", "position", "confidence", *SIZE_KEYS}
#: The size field a kind's size is read from (the label's ``size``).
MAIN_SIZE = {"step": "height", "bump": "height", "gap": "width", "bend": "amplitude", "ramp": "height"}


class CallableDetector:
    """A callable ``record -> list of faults`` as a detector (named for it: the callable had no ``name``).

    Everything else is the callable's own: a ``fit`` (a detector object that learns but has no ``name``),
    ``skipped``, ...; a plain function has nothing to fit.
    """

    def __init__(self, fn: Callable, name: str):
        self.fn, self.name = fn, name

    def __call__(self, record) -> list[dict]:
        return self.fn(record)

    def __getattr__(self, attr: str):  # only for what the instance itself lacks
        if attr == "fn":
            raise AttributeError(attr)
        return getattr(self.fn, attr)


def as_detector(obj: Any, name: str):
    """``obj`` as a detector named ``name``: a detector object as it is, a function wrapped, a class made one of
    (with no arguments, as :func:`.registry.register` takes a class: a factory)."""
    if not callable(obj):
        raise ParameterError(f"detector {name!r} = {obj!r} is invalid: allowed a callable record -> list of faults")
    if isinstance(obj, type):
        try:
            obj = obj()
        except Exception as exc:
            raise UserError(f"detector {name!r}: the class {obj.__name__} cannot be made with no arguments: "
                            f"{type(exc).__name__}: {exc}") from exc
        if not callable(obj):
            raise ParameterError(f"detector {name!r}: an instance of {type(obj).__name__} is not callable: allowed "
                                 "a class whose instances take a record and return a list of faults")
    if not hasattr(obj, "name"):
        obj = CallableDetector(obj, name)
    return obj


def check_faults(out: Any, detector: str, sample_id: int) -> list[dict]:
    """A detector's answer, checked: a list of fault dicts as the module docstring says, else a ``ParameterError``."""
    where = f"detector {detector!r} on sample {sample_id}"
    if not isinstance(out, (list, tuple)):
        raise ParameterError(f"{where} returned {type(out).__name__}: allowed a list of fault dicts")
    faults = []
    for i, f in enumerate(out):
        if not isinstance(f, dict):
            raise ParameterError(f"{where}: fault {i} is {type(f).__name__}: allowed a dict")
        unknown = sorted(set(f) - ALLOWED_KEYS)
        if unknown:
            raise ParameterError(f"{where}: fault {i} has unknown key(s) {', '.join(map(repr, unknown))}: allowed "
                                 f"{', '.join(sorted(ALLOWED_KEYS))}")
        if f.get("kind") not in FAULT_KINDS:
            raise ParameterError(f"{where}: fault {i} kind = {f.get('kind')!r}: allowed one of "
                                 f"{', '.join(FAULT_KINDS)}")
        if f.get("side") not in SIDES_OUT:
            raise ParameterError(f"{where}: fault {i} side = {f.get('side')!r}: allowed one of "
                                 f"{', '.join(SIDES_OUT)}")
        for key in ("position", *SIZE_KEYS, "confidence"):
            if key not in f:
                continue
            v = f[key]
            # Any real number: Python's, or numpy's scalars (float32, int64, ...), which a detector's arithmetic
            # gives; not a bool.
            ok = isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) and math.isfinite(v)
            if key == "confidence":
                ok = ok and 0.0 <= v <= 1.0
            if not ok:
                unit = "" if key == "confidence" else " m"
                allowed = "a number in [0, 1]" if key == "confidence" else "a finite number"
                raise ParameterError(f"{where}: fault {i} {key} = {v!r}{unit}: allowed {allowed}")
        if "position" not in f:
            raise ParameterError(f"{where}: fault {i} has no position: allowed a height in m")
        faults.append({k: (float(v) if k not in ("kind", "side") else v) for k, v in f.items()})
    return faults


def main_size(fault: dict) -> float | None:
    """The fault's main size (m) from its kind's size field, or None when it does not give it."""
    v = fault.get(MAIN_SIZE.get(fault.get("kind"), ""))
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)

