"""Named signals with units: the result object of every run.

A :class:`SimResult` holds time series by name (1-D arrays, or ``(n, 4)``
arrays for per-shoe signals), the unit of each, and a JSON-able ``meta``
dict (configuration, events, summary).  It saves to NPZ (arrays, exact) plus
a JSON side file, or to CSV (one column per scalar signal, ``name_i`` for
shoe ``i``) for spreadsheets, and loads back from NPZ.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hoist_mj.errors import InputFileError, ParameterError
from hoist_mj.io_safe import atomic_path, dumps, write_json


@dataclass
class SimResult:
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = sorted(set(self.signals) - set(self.units))
        if missing:
            raise ParameterError(f"signals without a unit: {missing}")

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; have {sorted(self.signals)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    @property
    def t(self) -> np.ndarray:
        return self.signals["t"]

    def save(self, path: str | Path) -> Path:
        """Write ``<path>.npz`` (signals and units) and ``<path>.json`` (meta, strict JSON).

        Each file is written under a temporary name and renamed when complete
        (:mod:`hoist_mj.io_safe`): an interruption never leaves a truncated
        file under either name.
        """
        path = Path(path)
        base = path.with_suffix("") if path.suffix in (".npz", ".json") else path
        arrays = {f"signal:{k}": v for k, v in self.signals.items()}
        arrays["units"] = np.array(dumps(self.units))
        with atomic_path(base.with_suffix(".npz")) as tmp:
            np.savez_compressed(tmp, **arrays)
        write_json(base.with_suffix(".json"), self.meta)
        return base.with_suffix(".npz")

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        path = Path(path)
        base = path.with_suffix("") if path.suffix in (".npz", ".json") else path
        npz = base.with_suffix(".npz")
        if npz.is_dir():
            raise InputFileError(f"result file {npz}: is a folder; allowed a .npz file written by SimResult.save")
        if not npz.is_file():
            raise InputFileError(f"result file {npz}: no such file")
        with np.load(npz) as data:
            signals = {k.split(":", 1)[1]: data[k] for k in data.files if k.startswith("signal:")}
            units = json.loads(str(data["units"]))
        meta_path = base.with_suffix(".json")
        meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        return cls(signals, units, meta)

    def to_csv(self, path: str | Path) -> Path:
        """One column per scalar signal, header ``name [unit]``; written atomically."""
        path = Path(path)
        cols, header = [], []
        for name, values in self.signals.items():
            values = np.asarray(values)
            if values.ndim == 1:
                cols.append(values)
                header.append(f"{name} [{self.units[name]}]")
            else:
                for j in range(values.shape[1]):
                    cols.append(values[:, j])
                    header.append(f"{name}_{j + 1} [{self.units[name]}]")
        with atomic_path(path) as tmp:  # never a truncated CSV under the final name
            np.savetxt(tmp, np.column_stack(cols), delimiter=",", header=",".join(header), comments="", fmt="%.10g")
        return path
