"""Validation shafts for the diagnosis, drawn from a seed: faults, background irregularity, cycle, plant mismatch.

Each shaft is one trip up a stretch of guides carrying the local faults of
every kind on both guides, with random irregularity under them, run on the
MuJoCo prototype with a plant that differs from the one the diagnosis assumes
(the mass and the roller stiffness off by +-``mismatch``).  What is drawn, and
why (docs/diagnosis.md repeats it with the numbers):

* ``length`` m of faulted guide, 3-8 faults per 100 m, each kind equally
  likely, each guide equally likely; on one guide the faults keep
  ``clearance`` apart, across guides they may overlap;
* sizes (step and ramp height, bump height, bend amplitude) log-uniform in
  3-20 mm, of either sign, except that a step or a dent away from the
  rollers is held to ``step_away_max`` (a deeper one at speed lifts the
  roller off its guide for tens of ms: the prototype reports a contact loss,
  which the estimator's linear model does not have),
  and the guide's running offset (steps and ramps stay) is steered back
  towards the line beyond 5 mm, so every face stays within the shoes' travel;
* open joints 10-40 mm wide; bump lengths 0.2-1 m, bends 1-6 m (bunton to
  bunton), ramps 0.3-3 m, all log-uniform (see ``MIN_BUMP_LENGTH``);
* background irregularity on both guides (ISO 8608 slope, wavelengths
  0.5-20 m) of RMS uniform in 0-1 mm;
* a trapezoid cycle from rest, cruise 6-12 m/s, acceleration and braking
  0.75-1.5 m/s^2;
* the controller from ``controllers`` (the realistic chain: the config's
  20 ms damper lag and MEMS sensors, ``SensorParams.realistic``).

Every draw comes from ``numpy.random.Generator(PCG64(seed))``: a seed is one
shaft on every machine.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from hoist_mj.model.config_io import config_from_dict, config_to_dict
from hoist_mj.model.damper_dynamics import DamperDynamicsParams
from hoist_mj.model.faults import Bend, Bump, Gap, Ramp, RandomIrregularity, Step
from hoist_mj.model.params import Config
from hoist_mj.model.sensors import SensorParams

LOCAL_KINDS = ("step", "bump", "gap", "bend", "ramp")
#: Shortest bump and bend the validation draws (m).  Chosen when the prototype flattened faces of 20-50 mm
#: (50-100 mm off by up to 25 %); it now builds them from the roller envelope, and the bounds are kept so
#: that the held-out seeds are the same shafts as in the earlier tables (docs/diagnosis.md).
MIN_BUMP_LENGTH = 0.2
MIN_BEND_LENGTH = 1.0
#: A guide's running offset (m) beyond which the next step or ramp goes back towards the line.
STEER_BEYOND = 0.005


@dataclass(frozen=True)
class ShaftSpec:
    """What the validation shafts are drawn from (SI: m, m/s, m/s^2; sizes in m)."""

    length: float = 100.0
    faults_per_100m: tuple[int, int] = (3, 8)
    kinds: tuple[str, ...] = LOCAL_KINDS
    size: tuple[float, float] = (0.003, 0.020)
    step_away_max: float = 0.008
    gap_width: tuple[float, float] = (0.010, 0.040)
    bump_length: tuple[float, float] = (MIN_BUMP_LENGTH, 1.0)
    bend_length: tuple[float, float] = (MIN_BEND_LENGTH, 6.0)
    ramp_length: tuple[float, float] = (0.3, 3.0)
    clearance: float = 0.5
    irregularity_rms: tuple[float, float] = (0.0, 0.001)
    wavelengths: tuple[float, float] = (0.5, 20.0)
    speed: tuple[float, float] = (6.0, 12.0)
    acceleration: tuple[float, float] = (0.75, 1.5)
    mismatch: float = 0.10
    controllers: tuple[str, ...] = ("none", "passive_on", "skyhook", "fuzzy_skyhook")
    #: Where the faulted stretch starts (m up the shaft; the container's centre starts at 0).
    first: float = 10.0


@dataclass(frozen=True)
class Shaft:
    """One drawn shaft: the plant and guides the prototype runs (``true``), the plant the diagnosis
    assumes (``nominal``: the same cycle, damper lag and sensors, no faults), the controller, and the
    local faults (the truth the diagnosis is scored on; the background irregularity is in ``true``)."""

    seed: int
    true: Config
    nominal: Config
    controller: str
    faults: tuple
    mass_factor: float
    k_r_factor: float
    irregularity_rms: tuple[float, float]


def _loguniform(rng, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _draw_fault(rng, kind: str, side: str, position: float, spec: ShaftSpec):
    """One fault of ``kind`` starting at ``position`` (m)."""
    size = _loguniform(rng, *spec.size)
    sign = 1.0 if rng.random() < 0.5 else -1.0
    if kind == "step":
        h = sign * size
        if h < 0:
            h = -min(size, spec.step_away_max)
        return Step(side=side, position=position, height=h)
    if kind == "gap":
        return Gap(side=side, position=position, width=float(rng.uniform(*spec.gap_width)))
    if kind == "bump":
        h = sign * size if sign > 0 else -min(size, spec.step_away_max)
        return Bump(side=side, position=position, height=h, length=_loguniform(rng, *spec.bump_length))
    if kind == "bend":
        return Bend(side=side, position=position, amplitude=sign * size,
                    length=_loguniform(rng, *spec.bend_length))
    return Ramp(side=side, position=position, height=sign * size, length=_loguniform(rng, *spec.ramp_length))


def _span_length(kind: str, spec: ShaftSpec) -> float:
    """Longest span (m) a fault of ``kind`` can have (for placing it)."""
    return {"step": 0.0, "gap": spec.gap_width[1], "bump": spec.bump_length[1], "bend": spec.bend_length[1],
            "ramp": spec.ramp_length[1]}[kind]


def draw_faults(rng, spec: ShaftSpec) -> tuple:
    """The local faults of one shaft, sorted by position (see the module docstring)."""
    lo, hi = spec.faults_per_100m
    count = int(round(rng.integers(lo, hi + 1) * spec.length / 100.0))
    kinds = [spec.kinds[int(rng.integers(len(spec.kinds)))] for _ in range(max(count, 1))]
    sides = ["A" if rng.random() < 0.5 else "B" for _ in kinds]
    placed: dict[str, list[tuple[float, float]]] = {"A": [], "B": []}
    faults = []
    # Place each in order along the shaft: draw a position, retry where it would crowd its guide.
    for kind, side in zip(kinds, sides):
        for _ in range(200):
            z = float(rng.uniform(spec.first, spec.first + spec.length - _span_length(kind, spec)))
            f = _draw_fault(rng, kind, side, round(z, 3), spec)
            a, b = f.span()
            if all(b + spec.clearance <= s0 or a >= s1 + spec.clearance for s0, s1 in placed[side]):
                break
        else:
            continue
        placed[side].append((a, b))
        faults.append(f)
    faults.sort(key=lambda f: f.span()[0])
    # Steer the running offsets in position order (placement order is not shaft order).
    out, running = [], {"A": 0.0, "B": 0.0}
    for f in faults:
        if f.kind in ("step", "ramp"):
            same_way = math.copysign(1.0, f.height) == math.copysign(1.0, running[f.side])
            if abs(running[f.side]) > STEER_BEYOND and same_way:
                h = -f.height
                if f.kind == "step" and h < 0:
                    h = -min(abs(h), spec.step_away_max)
                f = dataclasses.replace(f, height=h)
            running[f.side] += f.height
        out.append(f)
    return tuple(out)


def draw_shaft(seed: int, spec: ShaftSpec = ShaftSpec(), base: Config | None = None) -> Shaft:
    """Shaft ``seed``: its faults, background, cycle, controller and the two plants (see the module docstring)."""
    from hoist_mj.model.params import HoistParams

    rng = np.random.Generator(np.random.PCG64(seed))
    hoist = (base.hoist if base is not None else HoistParams())
    faults = draw_faults(rng, spec)
    top = spec.first + spec.length
    background = []
    rms = tuple(float(rng.uniform(*spec.irregularity_rms)) for _ in range(2))
    for side, r in zip(("A", "B"), rms):
        seed_b = int(rng.integers(0, 2**31 - 1))
        if r > 0:
            background.append(RandomIrregularity(side=side, rms=r, wavelength_min=spec.wavelengths[0],
                                                 wavelength_max=spec.wavelengths[1], seed=seed_b,
                                                 start=spec.first - 3.0, end=top + 3.0))
    speed = float(rng.uniform(*spec.speed))
    acc = float(rng.uniform(*spec.acceleration))
    dec = float(rng.uniform(*spec.acceleration))
    # Travel: until the lower shoes are 2 m past the faulted stretch.
    travel = round(top + hoist.l_h1 + 2.0 + 3.0, 1)
    v = min(speed, math.sqrt(2.0 * travel * acc * dec / (acc + dec)))
    stop = v / acc + (travel - 0.5 * v * v / acc - 0.5 * v * v / dec) / v + v / dec
    duration = math.ceil(stop + 1.0)
    controller = spec.controllers[int(rng.integers(len(spec.controllers)))]
    mass_factor = 1.0 + (spec.mismatch if rng.random() < 0.5 else -spec.mismatch)
    k_r_factor = 1.0 + (spec.mismatch if rng.random() < 0.5 else -spec.mismatch)
    lag = DamperDynamicsParams.realistic()
    sensors = SensorParams.realistic(seed=int(rng.integers(0, 2**31 - 1)))
    nominal = config_from_dict(config_to_dict(Config(hoist, (), _scenario(speed, acc, dec, travel, duration, lag,
                                                                         sensors))))
    true_dict = config_to_dict(nominal)
    true_dict["faults"] = [f.as_table() for f in (*faults, *background)]
    true_dict["hoist"]["m"] = hoist.m * mass_factor
    true_dict["hoist"]["k_r"] = hoist.k_r * k_r_factor
    true = config_from_dict(true_dict)
    return Shaft(seed=seed, true=true, nominal=nominal, controller=controller, faults=faults,
                 mass_factor=mass_factor, k_r_factor=k_r_factor, irregularity_rms=rms)


def _scenario(speed, acc, dec, travel, duration, lag, sensors):
    from hoist_mj.model.params import Scenario

    return Scenario(speed=speed, duration=float(duration), profile="trapezoid", acceleration=acc,
                    deceleration=dec, travel=travel, faults=(), damper=lag, sensors=sensors)
