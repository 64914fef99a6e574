"""Parameters of the hoist, the guide fault and the scenario (SI units).

One set of frozen dataclasses feeds both the analytic state-space model and
the MuJoCo prototype, so no number is typed twice.  Every field carries its
unit and its admissible range in its metadata; construction validates them and
raises :class:`hoist_mj.errors.ParameterError` (a ``ValueError``) naming the field, the value, the unit and what is
allowed.

Configs are read and written as TOML by :mod:`hoist_mj.model.config_io`.
Where each default comes from is recorded in ``models/README.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from hoist_mj.errors import ParameterError
from hoist_mj.model.damper_dynamics import DamperDynamicsParams
from hoist_mj.model.faults import KINDS, SIDES, Fault, Step, profiles
from hoist_mj.model.faults.base import label_of
from hoist_mj.model.fields import param as _f
from hoist_mj.model.fields import validate_numbers as _validate_numbers
from hoist_mj.model.fields import value_error
from hoist_mj.model.sensors import SensorParams

__all__ = [
    "FAULT_KINDS",
    "MAX_TICKS",
    "PROFILES",
    "SIDES",
    "Config",
    "GuideFault",
    "HoistParams",
    "Scenario",
    "check_config",
    "check_passable",
    "value_error",
]


@dataclass(frozen=True)
class HoistParams:
    """The container, its four roller cage shoes and the guides.

    Shoes 1 (side A) and 2 (side B) sit ``l_h1`` below the centre of mass,
    shoes 3 (side A) and 4 (side B) ``l_h2`` above it.
    """

    m: float = _f(11_700.0, "kg", "container mass")
    J: float = _f(48_555.0, "kg*m^2", "container pitch inertia about its centre of mass")
    l_h1: float = _f(3.31, "m", "centre of mass to lower shoes (1, 2)")
    l_h2: float = _f(4.69, "m", "centre of mass to upper shoes (3, 4)")
    m_r: float = _f(49.7, "kg", "mass of one roller cage shoe (moving part)")
    k_r: float = _f(3.45e5, "N/m", "roller tyre to guide contact stiffness")
    c_r: float = _f(483.0, "N*s/m", "roller tyre to guide contact damping")
    k_s: float = _f(6.11e5, "N/m", "buffer spring stiffness, shoe to container")
    c_s: float = _f(15_900.0, "N*s/m", "buffer damping, shoe to container")
    roller_radius: float = _f(0.15, "m", "roller radius")
    guide_span: float = _f(2.3, "m", "lateral distance between the faces of guides A and B")
    container_width: float = _f(1.5, "m", "lateral width of the container body")
    container_height: float = _f(8.0, "m", "height of the container body (visual and checks)")
    preload: float = _f(4000.0, "N", "buffer preload pressing each roller on its guide", "nonnegative")
    shoe_travel: float = _f(0.05, "m", "free stroke of a shoe on its slide (either way from rest)")
    roller_mass: float = _f(1.0, "kg", "roller rim outside the tyre compliance, part of m_r (prototype only)")

    def __post_init__(self) -> None:
        _validate_numbers(self)
        cls = "HoistParams"
        # Each shoe arm must leave room for the roller between container and guide.
        gap = 0.5 * (self.guide_span - self.container_width)
        if gap <= 2.0 * self.roller_radius:
            raise value_error(
                cls, "guide_span", self.guide_span, "m",
                f"a span leaving each side more than one roller diameter "
                f"(2*roller_radius = {2 * self.roller_radius:g} m) between container "
                f"(width {self.container_width:g} m) and guide, i.e. guide_span > "
                f"{self.container_width + 4 * self.roller_radius:g} m",
            )
        if self.roller_mass >= self.m_r:
            raise value_error(cls, "roller_mass", self.roller_mass, "kg",
                              f"< m_r ({self.m_r:g} kg): the rim is part of the shoe")
        if self.l_h1 + self.l_h2 > 2.0 * self.container_height:
            raise value_error(
                cls, "l_h1", self.l_h1, "m",
                f"shoe positions within the container: l_h1 + l_h2 <= 2*container_height "
                f"({2 * self.container_height:g} m)",
            )


#: Fault kinds (the registry is :data:`hoist_mj.model.faults.KINDS`).
FAULT_KINDS = tuple(KINDS)
#: Today's single fault, a step: kept under its old name.
GuideFault = Step
#: Hoisting cycles: constant speed (the paper's) or accelerate-cruise-decelerate from rest.
PROFILES = ("constant", "trapezoid")


#: Longest run, in control ticks: every tick is recorded in memory (~0.5 kB a
#: tick with the prototype's history), so 1e6 ticks (1000 s at 1 ms) is ~0.5 GB.
MAX_TICKS = 1_000_000


@dataclass(frozen=True)
class Scenario:
    """A run: the hoisting cycle, duration, time steps and the faults met on the way.

    ``profile = "constant"``: the container rises at ``speed`` from ``t = 0``.
    ``"trapezoid"``: it starts from rest, accelerates at ``acceleration`` to
    ``speed``, cruises, and decelerates at ``deceleration`` to stop after
    ``travel`` (a triangle when ``travel`` is too short to reach ``speed``); see
    :mod:`hoist_mj.model.motion`.
    """

    speed: float = _f(9.0, "m/s", "hoisting speed (container rises); the cruise speed of a trapezoid")
    duration: float = _f(8.0, "s", "simulated time")
    control_period: float = _f(0.001, "s", "controller tick and analytic-model sample period")
    physics_timestep: float = _f(0.0005, "s", "MuJoCo integration step; must divide control_period")
    start_height: float = _f(0.0, "m", "height of the container's centre of mass at t = 0", "any")
    window_delay: float = _f(0.0645, "s", "delay after the last roller centre leaves the last fault's envelope at "
                             "which the post-passage window of the Table 5 metrics starts", "nonnegative")
    profile: str = field(default="constant", metadata={"unit": "-", "doc": f"hoisting cycle, one of {PROFILES}"})
    acceleration: float = _f(0.8, "m/s^2", "trapezoid: acceleration from rest to speed")
    deceleration: float = _f(0.8, "m/s^2", "trapezoid: deceleration from speed to rest")
    travel: float = _f(100.0, "m", "trapezoid: distance from start to stop")
    faults: tuple = field(default=(Step(),), metadata={"unit": "-", "doc": "the guide faults"})
    damper: DamperDynamicsParams = field(default_factory=DamperDynamicsParams, metadata={
        "unit": "-", "doc": "the MR dampers' lag behind their current command ([damper]; ideal by default)"})
    sensors: SensorParams = field(default_factory=SensorParams, metadata={
        "unit": "-", "doc": "what the controller measures and how ([sensors]; ideal by default)"})

    def __post_init__(self) -> None:
        _validate_numbers(self)
        if self.profile not in PROFILES:
            raise value_error("Scenario", "profile", self.profile, "", f"one of {PROFILES}")
        if not isinstance(self.faults, tuple) or not all(isinstance(f, Fault) for f in self.faults):
            raise value_error("Scenario", "faults", self.faults, "", "a tuple of faults (hoist_mj.model.faults)")
        if not isinstance(self.damper, DamperDynamicsParams):
            raise value_error("Scenario", "damper", self.damper, "", "a DamperDynamicsParams")
        if not isinstance(self.sensors, SensorParams):
            raise value_error("Scenario", "sensors", self.sensors, "", "a SensorParams")
        if self.control_period > self.duration:
            raise value_error("Scenario", "control_period", self.control_period, "s",
                       f"<= duration ({self.duration:g} s)")
        ratio = self.control_period / self.physics_timestep
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise value_error("Scenario", "physics_timestep", self.physics_timestep, "s",
                       f"a step that divides control_period ({self.control_period:g} s) "
                       f"an integer number of times (ratio is {ratio:.6g})")
        ticks = self.duration / self.control_period
        if abs(ticks - round(ticks)) > 1e-9 * ticks:
            raise value_error("Scenario", "duration", self.duration, "s",
                              f"a whole number of control periods ({self.control_period:g} s): "
                              f"{ticks:.6g} periods is not")
        if ticks > MAX_TICKS:
            raise value_error("Scenario", "duration", self.duration, "s",
                              f"at most {MAX_TICKS:,} control periods ({MAX_TICKS * self.control_period:g} s "
                              f"at {self.control_period:g} s): a run records every tick in memory")

    @property
    def fault(self) -> Fault | None:
        """The first fault (the only one of a config with a ``[fault]`` table), or None."""
        return self.faults[0] if self.faults else None

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return int(round(self.control_period / self.physics_timestep))

    @property
    def n_ticks(self) -> int:
        """Number of control ticks in the run."""
        return int(round(self.duration / self.control_period))


class Config(NamedTuple):
    """The three parameter objects of a run (``scenario.faults is faults``)."""

    hoist: HoistParams
    faults: tuple
    scenario: Scenario

    @property
    def fault(self) -> Fault | None:
        """The first fault, or None (what ``fault.*`` override keys address)."""
        return self.faults[0] if self.faults else None


def check_passable(hoist: HoistParams, faults: tuple) -> None:
    """Refuse faults the rollers cannot pass, with a clear message.

    Each kind's own checks (a step of ``|height| >= roller_radius`` is a wall,
    a gap wider than a roller swallows it, ...), then per guide: no overlapping
    faults, and a face offset within the buffer's travel.
    """
    if isinstance(faults, Fault):
        faults = (faults,)
    for i, f in enumerate(faults):
        try:
            f.check_with(hoist)
        except ParameterError as exc:
            raise ParameterError(f"faults[{i}] ({f.kind}): {exc}") from None
    for side, prof in profiles(tuple(faults), hoist.roller_radius).items():
        # The summed face against the limits each fault meets alone: faults that coincide add.
        for z, jump in prof.jumps():
            if abs(jump) >= hoist.roller_radius:
                names = ", ".join(label_of(f, i) for i, f in prof.at(z))
                raise ParameterError(f"guide {side}: the face jumps by {jump:g} m at {z:g} m ({names} together), "
                                     f"allowed |jump| < roller_radius ({hoist.roller_radius:g} m): a taller step "
                                     "cannot be rolled over")
        big, where = prof.largest_offset_at()
        if big >= hoist.shoe_travel:
            names = ", ".join(label_of(f, i) for i, f in prof.at(where))
            raise ParameterError(f"guide {side}: the faults offset its face by up to {big:g} m (at {where:g} m: "
                                 f"{names}), allowed less than shoe_travel ({hoist.shoe_travel:g} m): the shoe "
                                 "would hit its end stop")


def check_config(cfg: Config) -> None:
    """Cross-object checks: passable faults, each met by a roller (at t = 0 or later)."""
    hoist, faults, scenario = cfg
    if scenario.faults != faults:
        raise ParameterError(f"Config.faults ({faults}) and Config.scenario.faults ({scenario.faults}) differ: "
                             "build the Config with the same faults in both (load_config and with_overrides do)")
    check_passable(hoist, faults)
    # A fault may lie under the rollers at t = 0 (a survey from 0 m): both plants start at rest on the
    # faces they stand on.  One wholly below the lower rollers would never be met.
    low_roller = scenario.start_height - hoist.l_h1 - hoist.roller_radius
    for i, f in enumerate(faults):
        a, b = f.span()
        if b <= low_roller:
            name = f.start_field
            raise ParameterError(
                f"faults[{i}] ({f.kind}): {type(f).__name__}.{name} puts the fault from {a!r} to {b!r} m, below the "
                f"lower rollers at t = 0 ({low_roller + hoist.roller_radius:g} m): allowed a fault that reaches "
                f"above {low_roller:g} m, which the rollers meet")
