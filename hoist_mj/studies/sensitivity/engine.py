"""One-at-a-time sensitivity of the first impact: the cases, the elasticities, the ranking (numbers only).

The source paper ("Semi-Active Control of Horizontal Vibrations for Mine
Hoisting Containers Using Fuzzy Skyhook Control Strategy", its Fig 8) varied one
parameter at a time on its virtual prototype, with no control, and took as index
the first impact acceleration of the container when it passes the guide fault.
Here the index is :func:`hoist_mj.studies.metrics.impact_peak`: the largest |lateral
acceleration| at the centre of mass (m/s^2) within 0.5 s of the first roller
meeting the step.

Ranges.  The paper's Table 2 (its ranges) is missing from every copy, so each
parameter is scaled by the same factors of its default (``FACTORS``):
0.5, 0.75, 1, 1.25, 1.5 -- i.e. +/-50 %, wide enough to span an empty to an
over-full conveyance (m, J), soft to hard polyurethane tyres (k_r, c_r),
buffer springs of half to one and a half the stiffness (k_s, c_s), a 1 to
3 cm step and 4.5 to 13.5 m/s hoisting -- plus 0.95 and 1.05, used only for the
local elasticity ``d ln(peak) / d ln(p)`` at the default (central difference
over the two points nearest the default on each side).

Every run is one case of :mod:`hoist_mj.studies.sweep` (controller ``none``), so the
sensitivity runs on any executor, streams its cases to ``results.csv`` and
resumes.  The comparison with the paper is :mod:`.paper`, the figures
:mod:`hoist_mj.views.sensitivity_figures`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hoist_mj.deprecation import renamed_keywords
from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import write_json
from hoist_mj.model.config_io import config_to_dict, parse_override_key
from hoist_mj.model.params import Config
from hoist_mj.studies import sweep
from hoist_mj.studies.sensitivity.paper import compare_with_paper, peak_mechanism

#: name in sensitivity.json -> (override key, unit, description), on the default config (a step).
PARAMETERS = {
    "m": ("hoist.m", "kg", "container mass"),
    "J": ("hoist.J", "kg*m^2", "container pitch inertia"),
    "m_r": ("hoist.m_r", "kg", "shoe mass"),
    "k_r": ("hoist.k_r", "N/m", "roller contact stiffness"),
    "c_r": ("hoist.c_r", "N*s/m", "roller contact damping"),
    "k_s": ("hoist.k_s", "N/m", "buffer stiffness"),
    "c_s": ("hoist.c_s", "N*s/m", "buffer damping"),
    "step_height": ("fault.height", "m", "guide step height"),
    "speed": ("scenario.speed", "m/s", "hoisting speed"),
}
#: The fault's size, by the kind of the first fault (the one the first impact meets first, as the paper's
#: step): kind -> (field, parameter name, description).  The size is what scales the fault's offset; a
#: surveyed profile's offsets are data with no one size, so it has none (the study varies the rest).
FAULT_SIZE = {
    "step": ("height", "step_height", "guide step height"),
    "bump": ("height", "bump_height", "embossment height"),
    "ramp": ("height", "ramp_height", "incline height"),
    "bend": ("amplitude", "bend_amplitude", "bow amplitude"),
    "gap": ("width", "gap_width", "open-joint width"),
    "random": ("rms", "random_rms", "irregularity RMS"),
}
#: Where the fault-size parameter sits in :data:`PARAMETERS` (its order in tables).
_SIZE_SLOT = "step_height"


def parameters_for(config: Config) -> dict:
    """The study's parameters for ``config``: :data:`PARAMETERS` with the first fault's own size
    (:data:`FAULT_SIZE`) in place of the step height, or without it for a surveyed profile.

    Refused (``ParameterError``, with the reason): no fault (the index is the
    impact at a fault), or a first fault of zero size (every run's index is 0).
    """
    if not config.faults:
        raise ParameterError("the config has no fault: the sensitivity index is the first-impact peak at a fault; "
                             "allowed a config with one ([fault] or [[faults]])")
    fault = config.faults[0]
    out = {}
    for name, spec in PARAMETERS.items():
        if name != _SIZE_SLOT:
            out[name] = spec
        elif fault.kind in FAULT_SIZE:
            fld, size_name, desc = FAULT_SIZE[fault.kind]
            unit = next(f.metadata.get("unit", "-") for f in dataclasses.fields(fault) if f.name == fld)
            value = getattr(fault, fld)
            if value == 0:
                raise ParameterError(f"faults[0] ({fault.kind}) {fld} = {value!r} {unit} is invalid for the "
                                     "sensitivity study: a fault of zero size gives a zero index in every run; "
                                     "allowed a fault of non-zero size")
            out[size_name] = (f"faults.0.{fld}", unit, desc)
    return out


def fault_size_note(config: Config) -> str:
    """Why the fault's size is not among the parameters ("" when it is)."""
    if config.faults and config.faults[0].kind not in FAULT_SIZE:
        return (f"faults[0] is a {config.faults[0].kind} fault: its offsets are data with no one size parameter, "
                "so its size is not varied")
    return ""


#: Multiples of each default (see the module docstring for why these).
FACTORS = (0.5, 0.75, 0.95, 1.0, 1.05, 1.25, 1.5)
CONTROLLER = "none"
#: A parameter whose impact peak moves less than this (relative) over its range is "flat".
FLAT_TOLERANCE = 1e-4
INDEX = "impact_peak: first-impact peak |container lateral acceleration| (m/s^2)"


def _check_factors(factors: Sequence[float]) -> tuple[float, ...]:
    fs = tuple(float(f) for f in factors)
    bad = [f for f in fs if not (math.isfinite(f) and f > 0)]
    if bad:
        raise ParameterError(f"factors = {list(factors)} is invalid: allowed finite multiples of the default > 0 "
                             f"(bad: {bad})")
    if 1.0 not in fs or not any(f < 1 for f in fs) or not any(f > 1 for f in fs):
        raise ParameterError(f"factors = {list(fs)} is invalid: allowed a list containing 1.0 and at least one factor "
                             "below and one above 1 (the elasticity is taken across the default)")
    if len(set(fs)) != len(fs):
        raise ParameterError(f"factors = {list(fs)} is invalid: repeated factor")
    return tuple(sorted(fs))


def _check_parameters(names: Sequence[str] | None, config: Config) -> list[str]:
    allowed = parameters_for(config)
    if names is None:
        return list(allowed)
    unknown = [n for n in names if n not in allowed]
    if unknown or not names:
        note = fault_size_note(config)
        raise ParameterError(f"parameters {list(names)} is invalid: allowed a non-empty subset of "
                             f"{', '.join(allowed)}" + (f" ({note})" if note else ""))
    if len(set(names)) != len(names):
        raise ParameterError(f"parameters {list(names)} is invalid: a parameter named more than once")
    return list(names)


def default_value(config: Config, name: str) -> float:
    """The value of parameter ``name`` in ``config`` (SI unit of its entry in :func:`parameters_for`)."""
    key = parameters_for(config)[name][0]
    section, index, fld = parse_override_key(key)
    obj = config.faults[index] if section == "faults" else getattr(config, section)
    return float(getattr(obj, fld))


@renamed_keywords(plant="plant_kind")
def make_cases(config: Config, parameters: Sequence[str] | None = None, factors: Sequence[float] = FACTORS,
               plant_kind: str = "prototype") -> tuple[list[sweep.Case], dict[str, list[tuple[float, sweep.Case]]]]:
    """The unique cases (the default run once) and, per parameter, ``[(value, case)]`` in factor order."""
    names = _check_parameters(parameters, config)
    spec = parameters_for(config)
    factors = _check_factors(factors)
    base = config_to_dict(config)
    default_case = sweep.Case(base, (), CONTROLLER, plant_kind)
    cases = [default_case]
    per: dict[str, list[tuple[float, sweep.Case]]] = {}
    for name in names:
        key = spec[name][0]
        p0 = default_value(config, name)
        per[name] = []
        for f in factors:
            if f == 1.0:
                per[name].append((p0, default_case))
                continue
            c = sweep.Case(base, ((key, p0 * f),), CONTROLLER, plant_kind)
            cases.append(c)
            per[name].append((p0 * f, c))
    return cases, per


# --------------------------------------------------------------------------- numbers of one parameter
def trend(values: Sequence[float], peaks: Sequence[float | None]) -> str:
    """``increasing``, ``decreasing``, ``flat`` (within ``FLAT_TOLERANCE``), ``non-monotonic`` or ``unknown``."""
    pts = [(v, p) for v, p in zip(values, peaks, strict=True) if p is not None]
    d = [b[1] - a[1] for a, b in zip(pts, pts[1:], strict=False)]
    if len(d) == 0:
        return "unknown"
    ref = max(abs(p) for _, p in pts)
    if ref == 0 or max(p for _, p in pts) - min(p for _, p in pts) <= FLAT_TOLERANCE * ref:
        return "flat"
    if all(x > 0 for x in d):
        return "increasing"
    if all(x < 0 for x in d):
        return "decreasing"
    return "non-monotonic"


def elasticity(values: Sequence[float], peaks: Sequence[float | None], p0: float) -> float:
    """``d ln(peak) / d ln(p)`` at ``p0``: central difference over its nearest neighbours (nan if missing)."""
    below = [(v, p) for v, p in zip(values, peaks, strict=True) if v < p0 and p is not None]
    above = [(v, p) for v, p in zip(values, peaks, strict=True) if v > p0 and p is not None]
    if not below or not above:
        return float("nan")
    (v1, p1), (v2, p2) = max(below), min(above)
    if p1 <= 0 or p2 <= 0:
        return float("nan")
    return math.log(p2 / p1) / math.log(v2 / v1)


def range_elasticity(values: Sequence[float], peaks: Sequence[float | None]) -> float:
    """Secant ``ln(peak_hi/peak_lo) / ln(p_hi/p_lo)`` over the whole range (nonlinearity shows as a gap)."""
    pts = [(v, p) for v, p in zip(values, peaks, strict=True) if p is not None and p > 0]
    if len(pts) < 2:
        return float("nan")
    (v1, p1), (v2, p2) = pts[0], pts[-1]
    return math.log(p2 / p1) / math.log(v2 / v1)


def study_context(config: Config, table: dict) -> dict:
    """Numbers the comparison with the paper quotes, all computed (SI units; ``None`` where unavailable).

    The model's shoe and translation modes (frequency, damping ratio), the
    roller's climb time over the step's envelope ``sqrt(2 R h) / v`` (a step only), the delay
    of the first-impact peak after the first contact at the default, and the
    shoes' positions about the centre of mass.
    """
    from hoist_mj.model.statespace import modal_summary

    modes = modal_summary(config.hoist)
    shoe = [md for md in modes if md.kind == "shoes"]
    trans = [md for md in modes if md.kind == "translation"]
    h = config.hoist
    delay = None
    for e in table.values():
        d = dict(zip(e["factors"], e.get("impact_peak_delay", []), strict=False))
        if d.get(1.0) is not None:
            delay = d[1.0]
            break
    return {"shoe_mode_hz": shoe[0].frequency_hz if shoe else None,
            "shoe_mode_damping_ratio": shoe[0].damping_ratio if shoe else None,
            "translation_mode_hz": trans[0].frequency_hz if trans else None,
            "envelope_climb_s": (math.sqrt(2.0 * h.roller_radius * abs(config.fault.height)) / config.scenario.speed
                                 if config.fault is not None and config.fault.kind == "step" else None),
            "peak_delay_s": delay, "l_h1_m": h.l_h1, "l_h2_m": h.l_h2}


# --------------------------------------------------------------------------- the study
@dataclass
class SensitivityResult:
    table: dict  # the content of sensitivity.json
    sweep: sweep.SweepResult
    comparison: list[dict]
    context: dict = field(default_factory=dict)  # numbers the comparison quotes (study_context)


def tabulate(config: Config, per: dict[str, list[tuple[float, sweep.Case]]],
             records: dict[str, dict]) -> tuple[dict, list[dict]]:
    """``({parameter: entry}, failures)`` from the case records (by key) of :func:`make_cases`' cases."""
    table: dict = {}
    failures = []
    spec = parameters_for(config)
    for name, pts in per.items():
        key, unit, desc = spec[name]
        values = [v for v, _ in pts]
        peaks, delays = [], []
        for v, c in pts:
            r = records[c.key]
            if r["status"] != "failed":  # a run with a warning has its numbers (its row says so)
                peaks.append(r["metrics"]["impact_peak"])
                delays.append(r["metrics"].get("impact_peak_delay"))
            else:
                peaks.append(None)
                delays.append(None)
                failures.append({"parameter": name, "value": v, "error": r["error"]})
        p0 = default_value(config, name)
        table[name] = {"values": values, "impact_peak": peaks, "key": key, "unit": unit, "description": desc,
                       "default": p0, "factors": [v / p0 for v in values], "impact_peak_delay": delays,
                       "elasticity": elasticity(values, peaks, p0),
                       "range_elasticity": range_elasticity(values, peaks), "trend": trend(values, peaks)}
    return table, failures


@renamed_keywords(plant="plant_kind", progress="show_progress")
def run_sensitivity(config: Config, out: str | Path, *, parameters: Sequence[str] | None = None,
                    factors: Sequence[float] = FACTORS, plant_kind: str = "prototype",
                    spec: sweep.ExecutorSpec | None = None, resume: bool = False, retry_failed: bool = False,
                    force: bool = False, show_progress: bool = True) -> SensitivityResult:
    """Run the one-at-a-time study and write ``sensitivity.json``, ``sensitivity_summary.json`` and ``results.csv``.

    The Fig 8 analogues are drawn from the result by
    :func:`hoist_mj.views.sensitivity_figures.write_figures` (``result.table``).

    Parameters
    ----------
    config : the default configuration (every parameter is scaled about it).
    out : output folder.
    parameters : subset of ``PARAMETERS`` (default: all nine).
    factors : multiples of each default; must contain 1 and straddle it.
    plant_kind : ``"prototype"`` (the paper's choice) or ``"analytic"``.
    spec, resume, retry_failed, force, show_progress : as :func:`hoist_mj.studies.sweep.run_sweep` (so a
        folder holding finished runs is refused unless ``resume`` or ``force``).
    """
    out = Path(out)
    cases, per = make_cases(config, parameters, factors, plant_kind)
    keys = [parameters_for(config)[n][0] for n in per]
    manifest = {"study": "sensitivity", "plant": plant_kind, "controller": CONTROLLER, "parameters": list(per),
                "factors": list(_check_factors(factors)), "base_config": config_to_dict(config)}
    res = sweep.run_sweep(cases, out, spec, resume=resume, retry_failed=retry_failed, force=force,
                          show_progress=show_progress, grid_keys=keys, label="sensitivity", manifest=manifest)
    table, failures = tabulate(config, per, {r["key"]: r for r in res.records})
    context = study_context(config, table)
    comparison = compare_with_paper(table, context)
    warnings = [{"case": dict(r["overrides"]), "warning": sweep.warning_text(r["warnings"])} for r in res.warned]
    doc = {"parameters": table, "index": INDEX, "plant": plant_kind, "controller": CONTROLLER, "failures": failures,
           "warnings": warnings,
           "context": context, "peak_mechanism": peak_mechanism(context), "comparison": comparison,
           "fault_size": fault_size_note(config) or None, "config": config_to_dict(config)}
    out.mkdir(parents=True, exist_ok=True)
    # sensitivity.json holds exactly {parameter: {...}}; the context goes beside it.
    write_json(out / "sensitivity.json", table, indent=1)
    write_json(out / "sensitivity_summary.json", doc, indent=1)
    return SensitivityResult(table, res, comparison, context)
