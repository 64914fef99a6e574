"""Fault detectors scored on a labelled dataset: the interface, the built-in ones, the matching and the leaderboard.

* :mod:`.base` -- what a detector is (a callable record -> faults, optionally ``fit``), the checks of its
  answers, the registry (:data:`REGISTRY`, :func:`register`);
* :mod:`.events` -- the signal processing the built-in detectors share (events, candidates, features);
* :mod:`.threshold` -- the baseline, a threshold on the acceleration peaks;
* :mod:`.classifier` -- gradient-boosted trees on the candidates' features (scikit-learn);
* :mod:`.scoring` -- matching predictions to labels, the figures of merit;
* :mod:`.leaderboard` -- :func:`run_detectors`: fit on ``train``, score on ``test`` and ``shift``.

The command is :mod:`hoist_mj.cli.detectors_cmd`, the figures :mod:`hoist_mj.views.detector_figures`.
"""

from hoist_mj.studies.detectors.base import as_detector, check_faults
from hoist_mj.studies.detectors.leaderboard import board_markdown, run_detectors
from hoist_mj.studies.detectors.registry import REGISTRY, make, register, unregister

__all__ = ["REGISTRY", "as_detector", "board_markdown", "check_faults", "make", "register", "run_detectors",
           "unregister"]
