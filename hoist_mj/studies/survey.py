"""A shaft survey: peak lateral acceleration and roller force per metre of shaft, one line per controller.

What a guide alignment survey shows (a decelerometer on the conveyance, read
against depth), computed from runs of the plant: the container's centre
travels up the shaft under the scenario's hoisting cycle; each metre of that
travel (``bin_length``) gets the largest |lateral acceleration| at the centre
of mass (m/s^2) and the largest roller-on-guide normal force of the four
rollers (N), with the faults' positions marked.  The acceleration is read
against one practitioner's bands (below 0.25 g acceptable, 0.25-0.5 g poor,
above 0.5 g critical; g = 9.80665 m/s^2).

Bins.  The bins tile the stretch the centre of mass travels, from its lowest
to its highest height, the last one ending at the top (so it may be shorter);
the metres of shaft in each band add up to that travel.  A bin must be at
least as long as the container travels in one recorded sample (the top speed
times the control period), or some bins would hold no sample; and at most the
travel itself (:func:`check_bin_length`, before any run).

Outputs (through :mod:`hoist_mj.io_safe`: written under a temporary name and
renamed, strict JSON): ``survey.csv`` (``position_m`` = centre of each bin,
then per controller ``<name>_peak_acc_m_s2`` and
``<name>_peak_roller_force_n``) and ``survey.json`` (per controller: metres
in each band, the worst metre, the run time; the bands as ``[lower, upper]`` in
m/s^2, ``null`` for no upper edge).  The chart (``survey.png``) is drawn from the
result's table by :func:`hoist_mj.views.survey_figure.plot`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import check_out_dir, write_json, write_text
from hoist_mj.model.config_io import config_to_dict
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config
from hoist_mj.sim import loop, plants
from hoist_mj.sim.events import run_warnings
from hoist_mj.sim.signals import SimResult

G = 9.80665
#: Band edges of peak lateral acceleration (m/s^2) and their names.
BANDS = ((0.25 * G, "acceptable"), (0.5 * G, "poor"), (float("inf"), "critical"))
#: A kind with at most this many faults gets a labelled line on the survey figure.
RARE_FAULTS = 10


def travel_range(config: Config) -> tuple[float, float]:
    """Lowest and highest height (m) of the centre of mass over the run (the hoisting law is monotonic)."""
    cycle = HoistCycle(config.scenario)
    return float(cycle.height_at(0.0)), float(cycle.height_at(config.scenario.duration))


def check_bin_length(bin_length, config: Config, flag: str = "--bin") -> float:
    """``bin_length`` (m) as a float if a survey of ``config`` can use it, else ``ParameterError`` (before any run).

    Allowed: at least the distance the container travels in one recorded
    sample (top speed x control period; shorter bins would hold no sample),
    at most the travel of the run (a longer bin would claim metres of shaft
    the run never reached).
    """
    sc = config.scenario
    try:
        length = float(bin_length)
    except (TypeError, ValueError):
        raise ParameterError(f"{flag} {bin_length!r} is invalid: allowed a length in m") from None
    lo, hi = travel_range(config)
    step = HoistCycle(sc).max_speed * sc.control_period
    if hi - lo < step:
        raise ParameterError(f"scenario: the container travels {hi - lo:g} m in the run: a survey needs it to "
                             f"move (allowed: a speed and duration that travel at least one sample, {step:g} m)")
    if not (math.isfinite(length) and step * (1 - 1e-9) <= length <= (hi - lo) * (1 + 1e-9)):
        raise ParameterError(
            f"{flag} {bin_length!r} m is invalid: allowed {step:g} m (the {HoistCycle(sc).max_speed:g} m/s top "
            f"speed x the {sc.control_period:g} s sample period: a shorter bin holds no sample) to {hi - lo:g} m "
            f"(the run's travel, {lo:g}-{hi:g} m)")
    return length


def bin_edges(lo: float, hi: float, bin_length: float) -> np.ndarray:
    """Edges (m) of bins of ``bin_length`` from ``lo``, the last bin ending at ``hi`` (it may be shorter)."""
    n = max(1, math.ceil((hi - lo) / bin_length - 1e-9))
    edges = lo + bin_length * np.arange(n + 1)
    edges[-1] = hi
    return edges


def per_metre(z: np.ndarray, values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Largest ``values`` over the samples whose height ``z`` (m) falls in each bin of ``edges`` (nan: none).

    Bins are ``[edge_i, edge_i+1)``; a sample at the top edge belongs to the last bin.
    """
    idx = np.clip(np.searchsorted(edges, z, side="right") - 1, 0, len(edges) - 2)
    out = np.full(len(edges) - 1, np.nan)
    ok = (z >= edges[0]) & (z <= edges[-1])
    np.fmax.at(out, idx[ok], values[ok])
    return out


def band_of(acc: float) -> str:
    for edge, name in BANDS:
        if acc < edge:
            return name
    return BANDS[-1][1]


def survey_table(results: dict[str, SimResult], config: Config, bin_length: float = 1.0) -> dict:
    """Per-metre peaks of every run (see the module docstring): ``{"position_m": ..., name: {...}}``."""
    cycle = HoistCycle(config.scenario)
    any_run = next(iter(results.values()))
    z = cycle.height(any_run.t)
    edges = bin_edges(float(z.min()), float(z.max()), bin_length)
    table = {"position_m": 0.5 * (edges[:-1] + edges[1:]), "bin_length_m": bin_length, "edges_m": edges}
    for name, res in results.items():
        acc = per_metre(z, np.abs(res["acc"]), edges)
        force = per_metre(z, np.max(res["roller_force"], axis=1), edges)
        table[name] = {"peak_acc": acc, "peak_roller_force": force}
    return table


def write_csv(table: dict, names: list[str], path: Path) -> Path:
    cols = ["position_m"] + [f"{n}_{k}" for n in names for k in ("peak_acc_m_s2", "peak_roller_force_n")]
    data = [table["position_m"]] + [table[n][k] for n in names for k in ("peak_acc", "peak_roller_force")]
    rows = np.column_stack(data)
    lines = [",".join(cols)] + [",".join("" if np.isnan(v) else f"{v:.6g}" for v in row) for row in rows]
    return write_text(path, "\n".join(lines) + "\n")


def summary(table: dict, names: list[str], wall: dict[str, float]) -> dict:
    out = {}
    widths = np.diff(table["edges_m"])  # the last bin may be shorter: the metres add up to the travel
    for n in names:
        acc = table[n]["peak_acc"]
        metres = {name: 0.0 for _, name in BANDS}
        for a, w in zip(acc, widths, strict=True):
            if np.isfinite(a):  # every bin holds a sample (check_bin_length)
                metres[band_of(a)] += float(w)
        k = int(np.nanargmax(acc))
        out[n] = {"metres_per_band": metres, "worst_position_m": float(table["position_m"][k]),
                  "worst_peak_acc_m_s2": float(acc[k]), "worst_band": band_of(float(acc[k])),
                  "peak_roller_force_n": float(np.nanmax(table[n]["peak_roller_force"])),
                  "wall_time_s": wall[n]}
    return out


@dataclass(frozen=True)
class SurveyResult:
    """A survey: ``doc`` (the content of ``survey.json``) and ``table`` (per-bin peaks, :func:`survey_table`)."""

    doc: dict
    table: dict
    controllers: list[str]


def run_survey(config: Config, out_dir: str | Path, controllers: list[str], plant_kind: str = "prototype",
               bin_length: float = 1.0, progress=None) -> SurveyResult:
    """Run each controller over the scenario and write ``survey.csv`` and ``survey.json``.

    Parameters
    ----------
    config : hoist, faults and scenario (typically a whole shaft and a hoisting cycle).
    out_dir : output folder (created).
    controllers : controller names, one line each.
    plant_kind : ``"prototype"`` or ``"analytic"``.
    bin_length : length of shaft per point (m).
    """
    from controllers import check_names

    if isinstance(controllers, str) or not controllers:
        raise ParameterError(f"controllers = {controllers!r} is invalid: allowed a non-empty list of controller names")
    controllers = check_names(controllers)
    out = check_out_dir(out_dir, "out_dir")  # before the runs: a bad folder costs nothing
    bin_length = check_bin_length(bin_length, config, "bin_length")
    plant = plants.make_plant(config, plant_kind)
    results, wall = {}, {}
    for i, name in enumerate(controllers):
        t0 = time.perf_counter()
        results[name] = loop.run(config, name, plant, progress=None if progress is None else (
            lambda k, n, i=i: progress(i * n + k, len(controllers) * n)))
        wall[name] = time.perf_counter() - t0
    table = survey_table(results, config, bin_length)
    files = [write_csv(table, controllers, out / "survey.csv")]
    lower = [0.0] + [edge for edge, _ in BANDS[:-1]]
    doc = {"controllers": summary(table, controllers, wall), "plant": plant_kind, "bin_length_m": bin_length,
           "travel_m": list(travel_range(config)),
           "bands_m_s2": {name: [lo, edge if math.isfinite(edge) else None]
                          for lo, (edge, name) in zip(lower, BANDS, strict=True)},
           "files": [str(f) for f in files], "config": config_to_dict(config),
           # Each run's warnings (contact lost, a guide face unresolved, ...), as compare gives them.
           "warnings": [f"{name}: {w}" for name in controllers for w in run_warnings(results[name].meta)]}
    write_json(out / "survey.json", doc, indent=1)
    return SurveyResult(doc, table, controllers)
