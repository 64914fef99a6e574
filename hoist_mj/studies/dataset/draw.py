"""One sample's draw: its split, its plant, motion, sensors, controller and faults, from ``(seed, i)`` alone.

Sample ``i`` uses its own generator, ``numpy.random.Generator(PCG64(SeedSequence([seed, i])))``
(numpy keeps that stream the same on every platform), and draws, in this
order: the split (one uniform for ``shift`` or not, one for train /
validation / test); every key of ``[segment]``, ``[motion]``, ``[hoist]``,
``[sensors]`` and ``[damper]`` in :data:`hoist_mj.studies.dataset.spec.SCHEMA`
order (a range: ``low + (high - low) u``, so a fixed value is exact; a
choice: one uniform against the cumulative weights); the sensor-noise seed;
the number of faults; per fault its kind, side, whether it points away from
the rollers and its size fields; and last where the faults sit.  Nothing
else enters, so a sample does not depend on ``n``, on the other samples, on
the worker that draws it or on the order samples are run in.

Steps and ramps leave their guide's face displaced, and the displacements of
one guide add up; a face wandering without bound would put the shoes on their
end stops.  So a step or ramp that would take its face further from the line
than the largest height the spec draws for them (:func:`wander_limit`) is
turned the other way (into the rollers rather than away, or back), and the
face wanders about the line as jointed guide lengths do.  The labels carry the
sign the fault was built with.

Placement.  The faults lie between ``START_MARGIN`` above the upper rollers at
the segment's start and the point the lower rollers reach ``tail`` seconds
before its end, so every roller passes every fault inside the record.  Their
order along the shaft is the order drawn; the free length (the stretch less
the faults' own extents and ``spacing`` between neighbours) is shared out by
``k`` sorted uniforms, which places ``k`` faults uniformly among all
placements that respect the spacing, with no rejection loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.damper_dynamics import DamperDynamicsParams
from hoist_mj.model.faults import Fault
from hoist_mj.model.params import Config, HoistParams, check_config
from hoist_mj.model.sensors import SensorParams
from hoist_mj.studies.dataset.spec import (
    DISPLACING_KINDS,
    EXTENT_FIELD,
    FAULT_KINDS,
    SCHEMA,
    SIGNED_KINDS,
    SIZE_FIELDS,
    SPLITS,
    START_MARGIN,
    DatasetSpec,
    covered_distance,
    segment_scenario,
)

#: The sections whose keys become one sampled parameter each (a ``samples`` column ``<section>_<key>``).
PARAMETER_SECTIONS = ("segment", "motion", "hoist", "sensors", "damper")
#: Sensor-noise seeds are drawn below this bound (``SensorParams.seed`` is any integer >= 0).
SENSOR_SEED_BOUND = 2**31


@dataclass(frozen=True)
class SampleDraw:
    """What sample ``index`` is: its split, its sampled parameters (``<section>_<key>``), its faults and config."""

    index: int
    split: str
    params: dict
    faults: tuple
    config: Config
    controller: str


def sample_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of sample ``index`` of a dataset seeded ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(index)])))


def _range(rng: np.random.Generator, pair) -> float:
    lo, hi = pair
    return lo + (hi - lo) * rng.random()  # exactly lo when lo == hi


def _choice(rng: np.random.Generator, weights: dict) -> str:
    names = list(weights)
    cum = np.cumsum([weights[k] for k in names])
    u = rng.random() * cum[-1]
    return names[min(int(np.searchsorted(cum, u, side="right")), len(names) - 1)]


def draw_split(rng: np.random.Generator, values: dict) -> str:
    shifted = rng.random() < values["splits.shift"]
    v = rng.random()
    if shifted:
        return "shift"
    cum = 0.0
    for s in SPLITS:
        cum += values[f"splits.{s}"]
        if v < cum:
            return s
    return next(s for s in reversed(SPLITS) if values[f"splits.{s}"] > 0)  # v at the top, rounding


def draw_sample(spec: DatasetSpec, index: int) -> SampleDraw:
    """Sample ``index`` of the dataset ``spec`` describes (see the module docstring for the draw order).

    Raises ``ParameterError`` if the drawn plant or faults are invalid (the
    spec's checks make that the rare corner the checks could not foresee; the
    generator records it as a failed sample).
    """
    rng = sample_rng(spec.seed, index)
    split = draw_split(rng, spec.values)
    vals = spec.resolved(split == "shift")
    params: dict = {}
    for path, leaf in SCHEMA.items():
        if path[0] not in PARAMETER_SECTIONS:
            continue
        key = ".".join(path)
        value = vals[key]
        if leaf.form == "choice":
            params["_".join(path)] = _choice(rng, value)
        elif isinstance(value, str):  # deceleration = "acceleration": the drawn acceleration
            params["_".join(path)] = params[f"motion_{value}"]
        elif leaf.form == "range":
            params["_".join(path)] = _range(rng, value)
        else:
            params["_".join(path)] = value
    params["sensors_seed"] = int(rng.integers(0, SENSOR_SEED_BOUND))
    hoist = HoistParams(**{p[1]: params[f"hoist_{p[1]}"] for p in SCHEMA if p[0] == "hoist"})
    faults = _draw_faults(rng, spec, split == "shift", vals, params, hoist)
    sensors = SensorParams(seed=params["sensors_seed"], **{p[1]: params[f"sensors_{p[1]}"] for p in SCHEMA
                                                           if p[0] == "sensors"})
    damper = DamperDynamicsParams(**{p[1]: params[f"damper_{p[1]}"] for p in SCHEMA if p[0] == "damper"})
    scenario = segment_scenario(params["motion_profile"], params["motion_speed"], params["motion_acceleration"],
                         params["motion_deceleration"], params["motion_travel"], params["segment_duration"],
                         start_height=params["segment_start_height"], faults=faults, damper=damper, sensors=sensors)
    config = Config(hoist, faults, scenario)
    check_config(config)
    return SampleDraw(index, split, params, faults, config, params["segment_controller"])


def _draw_faults(rng, spec: DatasetSpec, shifted: bool, vals: dict, params: dict,
                 hoist: HoistParams) -> tuple[Fault, ...]:
    lo_n, hi_n = vals["faults.count"]
    count = int(rng.integers(lo_n, hi_n + 1))
    kinds = spec.kinds(shifted)
    drawn = []
    for _ in range(count):
        kind = _choice(rng, kinds)
        side = _choice(rng, vals["faults.side"])
        away = kind in SIGNED_KINDS and rng.random() < vals[f"faults.{kind}.away"]
        sizes = {}
        for fname in SIZE_FIELDS[kind]:
            x = _range(rng, vals[f"faults.{kind}.{fname}"])
            sizes[fname] = -x if away and fname != "length" else x
        drawn.append((kind, side, sizes))
    if not drawn:
        return ()
    duration, tail = params["segment_duration"], vals["segment.tail"]
    start = params["segment_start_height"]
    risen = covered_distance(params["motion_profile"], params["motion_speed"], params["motion_acceleration"],
                             params["motion_deceleration"], params["motion_travel"], duration, duration - tail)
    lo = start + hoist.l_h2 + hoist.roller_radius + START_MARGIN
    hi = start + risen - hoist.l_h1 - hoist.roller_radius
    extents = [sizes[EXTENT_FIELD[kind]] if EXTENT_FIELD[kind] else 0.0 for kind, _, sizes in drawn]
    spacing = vals["faults.spacing"]
    free = (hi - lo) - sum(extents) - (len(drawn) - 1) * spacing
    if free < 0:
        raise ParameterError(f"the {len(drawn)} faults drawn need {hi - lo - free:g} m and the segment leaves "
                             f"{hi - lo:g} m")
    offsets = np.sort(rng.random(len(drawn))) * free
    limit = wander_limit(vals, spec.kinds(shifted))
    faults = []
    used = 0.0
    level = {"A": 0.0, "B": 0.0}  # each face's offset from the line after the faults so far (m)
    for (kind, side, sizes), ext, u in zip(drawn, extents, offsets):
        position = lo + float(u) + used
        if kind in DISPLACING_KINDS:
            if abs(level[side] + sizes["height"]) > limit:
                sizes = {**sizes, "height": -sizes["height"]}  # the face wanders about the line
            level[side] += sizes["height"]
        faults.append(FAULT_KINDS[kind](side=side, position=position, **sizes))
        used += ext + spacing
    return tuple(faults)


def wander_limit(vals: dict, kinds) -> float:
    """How far (m) steps and ramps may take a face from the line: the largest height they are drawn with."""
    return max((vals[f"faults.{k}.height"][1] for k in DISPLACING_KINDS if k in kinds), default=0.0)


def fault_label(fault: Fault) -> dict:
    """A fault as its label: kind, side, position, end (m) and every size field (NaN where the kind has none)."""
    table = fault.as_table()
    _, b = fault.span()
    row = {"kind": table["kind"], "side": table["side"], "position": float(table["position"]), "end": float(b)}
    for fname in ("height", "length", "width", "amplitude"):
        row[fname] = float(table[fname]) if fname in table else math.nan
    row["size"] = float(table[SIZE_FIELDS[fault.kind][0]])
    return row
