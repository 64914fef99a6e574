"""Labelled guide-fault datasets: trip segments on the MuJoCo prototype, drawn from a spec, written as Parquet.

The package in the order the data flows:

* :mod:`.spec` -- the spec file (TOML): distributions of the plant, motion, sensors, controller and faults;
* :mod:`.draw` -- sample ``i``'s split, parameters and faults from ``(seed, i)`` alone;
* :mod:`.record` -- a run's record channels (the adapter to issue 17's record format);
* :mod:`.shards` -- one worker's block of samples, run and written as one Parquet file;
* :mod:`.engine` -- :func:`build_dataset`: the folder, the executors, resume, the labels;
* :mod:`.card` -- the folder's ``README.md``;
* :mod:`.load` -- reading a dataset back (records and labels per split).

The command is :mod:`hoist_mj.cli.dataset_cmd`; the detectors scored on a
dataset are :mod:`hoist_mj.studies.detectors`.
"""

from hoist_mj.studies.dataset.draw import SampleDraw, draw_sample
from hoist_mj.studies.dataset.engine import DatasetResult, build_dataset, shard_plan
from hoist_mj.studies.dataset.record import RECORD_CHANNELS, record_channels
from hoist_mj.studies.dataset.spec import DatasetSpec, load_spec, spec_from_dict

__all__ = ["RECORD_CHANNELS", "DatasetResult", "DatasetSpec", "SampleDraw", "build_dataset", "draw_sample",
           "load_spec", "record_channels", "shard_plan", "spec_from_dict"]
