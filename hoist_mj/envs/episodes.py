"""Where an environment's episodes come from: a scenario file's train (or held-out) set, or random faults.

An episode is one scenario: a config dict in the TOML layout
(``hoist_mj.model.config_io``), the hardware's sections (``[damper]`` lag and
``[sensors]``) applied over it.  Two sources:

* a scenario file in the controller benchmark's format
  (``examples/benchmark.toml``: ``[train.NAME]`` and ``[heldout.NAME]`` tables,
  :func:`hoist_mj.studies.benchmark.load_scenarios`): each episode is one of the
  chosen role's scenarios, drawn uniformly, or named in ``reset(options=...)``;
* a :class:`FaultDistribution`: each episode draws one guide fault (kind, guide,
  size, sign), a container mass and a hoisting speed.

The hardware is ``"ideal"`` (the paper's assumptions) or ``"realistic"``: the
benchmark's realistic leaderboard, a 20 ms damper lag and MEMS sensors with
estimated velocities (:func:`hoist_mj.cli.benchmark_cmd.realism`), or a dict of
config sections of one's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict, config_to_dict, load_config
from hoist_mj.model.fields import value_error
from hoist_mj.model.params import Config

#: Hardware an environment can run on (or a dict of config sections).
HARDWARE = ("ideal", "realistic")
#: Fault kinds a :class:`FaultDistribution` can draw.
DRAWN_KINDS = ("step", "bump", "ramp", "bend")


def hardware_sections(hardware) -> dict:
    """Config sections for ``hardware``: ``"ideal"`` (none), ``"realistic"`` (the benchmark's) or a dict as given."""
    if isinstance(hardware, dict):
        return hardware
    if hardware not in HARDWARE:
        raise ParameterError(f"hardware = {hardware!r} is invalid: allowed one of {', '.join(map(repr, HARDWARE))} "
                             "or a dict of config sections (e.g. {'damper': {'time_constant_up': 0.02}})")
    # The benchmark's own definition, so the environment's realistic hardware is its leaderboard's.
    from hoist_mj.studies.benchmark import hardware as leaderboard_hardware

    return leaderboard_hardware(hardware)


def merge(base: dict, over: dict) -> dict:
    """``over``'s sections applied over ``base`` (nested dicts merged, everything else replaced)."""
    from hoist_mj.model.config_io import merge_sections

    return merge_sections(base, over)


def _pair(owner: str, name: str, value, unit: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in value)
    except (TypeError, ValueError):
        raise value_error(owner, name, value, unit, "a pair (low, high) of finite numbers > 0, low <= high") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
        raise value_error(owner, name, value, unit, "a pair (low, high) of finite numbers > 0, low <= high")
    return lo, hi


@dataclass(frozen=True)
class FaultDistribution:
    """Random episodes: one guide fault each, on a container of random mass at a random speed (SI).

    ==================  ========  ===============================================================
    field               unit      meaning
    ==================  ========  ===============================================================
    kinds               -         fault kinds drawn uniformly (of ``step``, ``bump``, ``ramp``, ``bend``)
    sides               -         guides drawn uniformly (``"A"``, ``"B"``)
    size                m         (low, high): height of a step, bump or ramp, amplitude of a bend
    away_probability    -         chance the fault points away from its rollers (negative offset)
    position            m         where the fault starts up the shaft
    mass                kg        (low, high) container mass; ``J`` scales with it from the base config
    speed               m/s       (low, high) hoisting speed (constant)
    duration            s         length of an episode
    bump_length         m         length of a bump
    ramp_length         m         length of a ramp
    bend_length         m         length of a bend
    ==================  ========  ===============================================================

    Each range is drawn uniformly.  The defaults span the benchmark's scenarios
    (5 to 20 mm faults, 8 to 13 t, 6 to 12 m/s, 5 s).
    """

    kinds: tuple[str, ...] = DRAWN_KINDS
    sides: tuple[str, ...] = ("A", "B")
    size: tuple[float, float] = (0.005, 0.02)
    away_probability: float = 0.25
    position: float = 8.5
    mass: tuple[float, float] = (8000.0, 13000.0)
    speed: tuple[float, float] = (6.0, 12.0)
    duration: float = 5.0
    bump_length: float = 0.4
    ramp_length: float = 1.0
    bend_length: float = 5.0

    def __post_init__(self) -> None:
        owner = "FaultDistribution"
        kinds, sides = tuple(self.kinds), tuple(self.sides)
        if not kinds or any(k not in DRAWN_KINDS for k in kinds):
            raise value_error(owner, "kinds", self.kinds, "", f"a non-empty list of {', '.join(DRAWN_KINDS)}")
        if not sides or any(s not in ("A", "B") for s in sides):
            raise value_error(owner, "sides", self.sides, "", "a non-empty list of 'A', 'B'")
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "sides", sides)
        for name, unit in (("size", "m"), ("mass", "kg"), ("speed", "m/s")):
            object.__setattr__(self, name, _pair(owner, name, getattr(self, name), unit))
        p = self.away_probability
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not (0.0 <= p <= 1.0):
            raise value_error(owner, "away_probability", p, "", "a number in [0, 1]")
        for name, unit in (("position", "m"), ("duration", "s"), ("bump_length", "m"), ("ramp_length", "m"),
                           ("bend_length", "m")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise value_error(owner, name, v, unit, "a finite number > 0")

    @classmethod
    def from_dict(cls, table: dict) -> FaultDistribution:
        """From a dict of its fields (a misspelled key is refused, naming the allowed ones)."""
        if not isinstance(table, dict):
            raise value_error("FaultDistribution", "table", table, "", "a dict of its fields")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ParameterError(f"FaultDistribution: unknown field(s) {', '.join(map(repr, unknown))}: allowed "
                                 f"{', '.join(sorted(known))}")
        return cls(**table)

    def draw(self, rng: np.random.Generator, base: dict) -> tuple[str, dict]:
        """``(name, config dict)`` of one random episode over ``base`` (a config dict)."""
        kind = self.kinds[int(rng.integers(len(self.kinds)))]
        side = self.sides[int(rng.integers(len(self.sides)))]
        size = float(rng.uniform(*self.size))
        sign = -1.0 if rng.random() < self.away_probability else 1.0
        mass = float(rng.uniform(*self.mass))
        speed = float(rng.uniform(*self.speed))
        fault = {"kind": kind, "side": side, "position": self.position}
        if kind == "bend":
            fault.update(amplitude=sign * size, length=self.bend_length)
        else:
            fault["height"] = sign * size
            if kind in ("bump", "ramp"):
                fault["length"] = self.bump_length if kind == "bump" else self.ramp_length
        hoist = base.get("hoist", {})
        m0 = float(hoist.get("m", 0.0)) or mass
        j = float(hoist["J"]) * mass / m0 if "J" in hoist else None
        over = {"hoist": {"m": mass, **({"J": j} if j is not None else {})}, "faults": [fault],
                "scenario": {"duration": self.duration, "speed": speed, "profile": "constant"}}
        name = f"{kind}_{side}_{sign * size * 1e3:+.1f}mm_{mass / 1e3:.1f}t_{speed:.1f}mps"
        return name, merge(base, over)


def base_config(config) -> dict:
    """A config dict from ``config``: ``None`` (the defaults), a :class:`Config`, a TOML path or a config dict."""
    if config is None:
        return config_to_dict(config_from_dict({}))
    if isinstance(config, Config):
        return config_to_dict(config)
    if isinstance(config, (str, Path)):
        return config_to_dict(load_config(config))
    if isinstance(config, dict):
        return config_to_dict(config_from_dict(config))
    raise value_error("SemiActiveEnv", "config", config, "", "None, a Config, a TOML file or a config dict")


class EpisodeSource:
    """Draws episodes: ``draw(rng, name=None) -> (name, config dict)`` (see the module docstring).

    Parameters
    ----------
    scenarios : a scenario file (the benchmark's format; ``None``: ``examples/benchmark.toml``), used
        when ``faults`` is not given.
    role : ``"train"`` or ``"heldout"``: which of the file's sets.
    faults : a :class:`FaultDistribution` (or a dict of its fields) instead of a file.
    hardware : ``"ideal"``, ``"realistic"`` or a dict of config sections applied over every episode.
    config : the base config the scenarios apply over (``None``: the defaults; a ``Config``, a TOML path
        or a config dict).
    """

    def __init__(self, scenarios=None, role: str = "train", faults=None, hardware="ideal", config=None):
        from hoist_mj.studies.benchmark import ROLES, load_scenarios

        self.base = base_config(config)
        self.extra = hardware_sections(hardware)
        if faults is not None and scenarios is not None:
            raise ParameterError("SemiActiveEnv: give scenarios (a scenario file) or faults (a FaultDistribution), "
                                 "not both")
        if isinstance(faults, dict):
            faults = FaultDistribution.from_dict(faults)
        if faults is not None and not isinstance(faults, FaultDistribution):
            raise value_error("SemiActiveEnv", "faults", faults, "", "a FaultDistribution or a dict of its fields")
        self.faults = faults
        self.fixed: dict[str, dict] = {}
        if faults is None:
            if role not in ROLES:
                raise value_error("SemiActiveEnv", "role", role, "", f"one of {', '.join(map(repr, ROLES))}")
            sset = load_scenarios(scenarios, base=self.base)
            self.fixed = {name: merge(cfg, self.extra) for name, cfg in getattr(sset, role).items()}
            self.source = sset.source
        else:
            self.source = repr(faults)
        # Refused here, not at the first reset: a bad hardware dict names itself now.
        for name, cfg in list(self.fixed.items())[:1] or [("base", merge(self.base, self.extra))]:
            try:
                config_from_dict(cfg)
            except (ValueError, TypeError) as exc:
                raise ParameterError(f"SemiActiveEnv: scenario {name!r} with hardware {self.extra!r}: {exc}") from None

    @property
    def names(self) -> tuple[str, ...]:
        """The fixed scenarios' names (empty for a fault distribution)."""
        return tuple(self.fixed)

    def draw(self, rng: np.random.Generator, name: str | None = None) -> tuple[str, dict]:
        if name is not None:
            if name not in self.fixed:
                allowed = ", ".join(map(repr, self.fixed)) if self.fixed else "none (episodes are drawn from faults)"
                raise ParameterError(f"reset(options={{'scenario': {name!r}}}) is invalid: allowed {allowed}")
            return name, self.fixed[name]
        if self.faults is None:
            names = self.names
            name = names[int(rng.integers(len(names)))]
            return name, self.fixed[name]
        name, cfg = self.faults.draw(rng, self.base)
        return name, merge(cfg, self.extra)
