"""Guide faults from a measured trip: channels, the plant's scale, templates, the search, open joints, identify.

Public entry points: :func:`diagnose` (a record and a config in, a
:class:`Diagnosis` out) and :func:`detector` (the same as a callable from a
record to a list of :class:`FoundFault`, the interface any detector offers).
docs/diagnosis.md explains the method and its validation.
"""

from hoist_mj.studies.diagnosis.estimator import detector, diagnose
from hoist_mj.studies.diagnosis.result import Detector, Diagnosis, FoundFault

__all__ = ["Detector", "Diagnosis", "FoundFault", "detector", "diagnose"]
