"""One-at-a-time sensitivity of the first impact (the paper's Fig 8).

:mod:`.engine` runs the cases and computes the elasticities and the ranking;
:mod:`.paper` compares them with the paper's findings, in prose.  The figures
are :mod:`hoist_mj.views.sensitivity_figures`, the command
:mod:`hoist_mj.cli.sensitivity_cmd`.
"""

from hoist_mj.studies.sensitivity.engine import (
    CONTROLLER,
    FACTORS,
    FAULT_SIZE,
    FLAT_TOLERANCE,
    PARAMETERS,
    SensitivityResult,
    default_value,
    elasticity,
    fault_size_note,
    make_cases,
    parameters_for,
    range_elasticity,
    run_sensitivity,
    study_context,
    tabulate,
    trend,
)
from hoist_mj.studies.sensitivity.paper import (
    MARKS,
    PAPER_FINDINGS,
    TIE_TOLERANCE,
    compare_with_paper,
    peak_mechanism,
    ranking,
    reason,
)

__all__ = ["CONTROLLER", "FACTORS", "FAULT_SIZE", "FLAT_TOLERANCE", "MARKS", "PAPER_FINDINGS", "PARAMETERS",
           "TIE_TOLERANCE",
           "SensitivityResult", "compare_with_paper", "default_value", "elasticity", "fault_size_note", "make_cases",
           "parameters_for", "peak_mechanism",
           "range_elasticity", "ranking", "reason", "run_sensitivity", "study_context", "tabulate", "trend"]
