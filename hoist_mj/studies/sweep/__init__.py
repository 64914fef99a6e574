"""Parameter sweeps: many co-simulation cases on one machine or a Dask cluster, recorded as they finish.

The package in the order the data flows:

* :mod:`.cases` -- the grid file, the cases (grid x controllers) and their keys;
* :mod:`.executors` -- where the cases run (in process, a process pool, Dask);
* :mod:`.folder` -- the output folder's check: one driver, finished results never deleted unasked;
* :mod:`.engine` -- :func:`run_sweep`: each case run, recorded, resumable, reduced against ``none``;
* :mod:`.events` -- which of a run's events make a case a ``warning``;
* :mod:`.store` -- the files: ``cases/<key>.json``, ``results.csv``, ``sweep.json``, written atomically.

The figure is :mod:`hoist_mj.views.sweep_heatmap`, the command :mod:`hoist_mj.cli.sweep_cmd`.
"""

from hoist_mj.progress import progress_bar
from hoist_mj.studies.sweep.cases import (
    RECORD_VERSION,
    Case,
    check_controllers,
    check_key,
    code_version,
    load_grid,
    make_cases,
    normalise,
    unit_of,
)
from hoist_mj.studies.sweep.engine import BASELINE, SweepResult, baseline_reductions, run_case, run_sweep
from hoist_mj.studies.sweep.events import WARNING_EVENTS, run_warnings, warning_text
from hoist_mj.studies.sweep.executors import ExecutorSpec, SerialExecutor, executor, warm_up
from hoist_mj.studies.sweep.store import (
    METRIC_COLUMNS,
    REDUCTION_COLUMNS,
    TAIL_COLUMNS,
    columns,
    csv_row,
    load_records,
    read_manifest,
    read_results,
)

__all__ = ["BASELINE", "METRIC_COLUMNS", "RECORD_VERSION", "REDUCTION_COLUMNS", "TAIL_COLUMNS", "Case",
           "ExecutorSpec", "SerialExecutor", "SweepResult", "baseline_reductions", "check_controllers", "check_key",
           "code_version", "columns", "csv_row", "executor", "load_grid", "load_records", "make_cases", "normalise",
           "progress_bar", "read_manifest", "read_results", "run_case", "run_sweep", "run_warnings", "unit_of",
           "WARNING_EVENTS", "warm_up", "warning_text"]
