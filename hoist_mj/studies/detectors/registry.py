"""The detectors by name: the built-in ones and the user's (``register``, ``--detector module:function``).

Kept apart from :mod:`hoist_mj.studies.detectors.base` (the interface every detector
meets), which the built-in detectors import: the registry imports them, not the
other way round.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hoist_mj.errors import ParameterError
from hoist_mj.studies.detectors.base import as_detector


def _threshold():
    from hoist_mj.studies.detectors.threshold import ThresholdPeak

    return ThresholdPeak()


def _classifier():
    from hoist_mj.studies.detectors.classifier import SklearnClassifier

    return SklearnClassifier()


def _diagnose():
    from hoist_mj.studies.detectors.diagnose import DiagnoseDetector

    return DiagnoseDetector()


#: Detector name -> factory of a fresh detector.  ``diagnose`` is issue 17's model-based diagnosis on the
#: nominal plant the record carries in ``record.attrs["config"]`` (:mod:`.diagnose`).
REGISTRY: dict[str, Callable[[], Any]] = {
    "diagnose": _diagnose,
    "threshold_peak": _threshold,
    "sklearn_classifier": _classifier,
}


def register(name: str, detector: Any) -> None:
    """Add a detector under ``name``: a function ``record -> faults``, a detector object, or a factory class."""
    if not isinstance(name, str) or not name.strip():
        raise ParameterError(f"detector name {name!r} is invalid: allowed a non-empty string")
    if not callable(detector):
        raise ParameterError(f"detector {name!r} = {detector!r} is invalid: allowed a callable record -> faults")
    if isinstance(detector, type):
        REGISTRY[name] = detector
    else:
        REGISTRY[name] = lambda: as_detector(detector, name)


def unregister(name: str) -> None:
    REGISTRY.pop(name, None)


def make(name: str):
    """A fresh detector by registry name."""
    if name not in REGISTRY:
        raise ParameterError(f"unknown detector {name!r}: allowed {', '.join(REGISTRY)}")
    return as_detector(REGISTRY[name](), name)


def load_user_detector(ref: str) -> tuple[str, Any]:
    """``module:attribute`` or ``path/to/file.py:attribute`` -> ``(attribute, the object)`` (``--detector``)."""
    mod_ref, sep, attr = ref.rpartition(":")
    if not sep or not mod_ref or not attr:
        raise ParameterError(f"--detector {ref!r} is invalid: allowed module:function or path/file.py:function")
    try:
        if mod_ref.endswith(".py"):
            path = Path(mod_ref)
            if not path.is_file():
                raise ParameterError(f"--detector {ref!r}: no such file {path}")
            spec = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        else:
            module = importlib.import_module(mod_ref)
    except ParameterError:
        raise
    except Exception as exc:  # the user's code failed to import: say so in one line
        raise ParameterError(f"--detector {ref!r}: cannot import {mod_ref}: {type(exc).__name__}: {exc}") from None
    if not hasattr(module, attr):
        raise ParameterError(f"--detector {ref!r}: {mod_ref} has no {attr!r}")
    return attr, getattr(module, attr)
