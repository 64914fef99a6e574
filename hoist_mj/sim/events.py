"""What happened in a run, the same record for every plant: contact losses, end stops, energy runaway."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from hoist_mj.model.guide import guide_profiles, shoe_side_signs
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config
from hoist_mj.sim.contact import SHOES, ContactLoss, contact_losses, split_losses

#: Lateral energy above this multiple of the energy a fault can inject counts
#: as a runaway (a stable run stays below 1).
RUNAWAY_ENERGY_FACTOR = 10.0
#: What the runaway line is a multiple of: the faults' energy, or (when they inject less, e.g. no fault or a
#: 0-height step) the energy that lifts one roller off its guide (:func:`lift_off_energy`).
REFERENCE_FAULT, REFERENCE_LIFT_OFF = "fault", "lift-off"


@dataclass(frozen=True)
class Events:
    """Events of one run (from its recorded signals), with the same fields on every plant.

    ==========================  =====  ============================================================
    field                       unit   meaning
    ==========================  =====  ============================================================
    contact_losses              -      rollers off their guide for longer than ``RIM_BOUNCE_MAX_S``
    brief_losses                -      losses up to ``RIM_BOUNCE_MAX_S`` (on the prototype: rim bounces)
    end_stop_hits               -      shoes (1-4) whose buffer reached its free stroke ``shoe_travel``
    energy_runaway              -      lateral energy above ``RUNAWAY_ENERGY_FACTOR`` x the reference
    min_roller_force_n          N      lowest guide-on-roller normal force
    min_tyre_force_n            N      lowest tyre force on a shoe
    max_lateral_energy_j        J      largest lateral mechanical energy about rest
    fault_energy_scale_j        J      the reference: the energy the faults can plausibly inject
                                       (:func:`fault_energy_scale`), at least :func:`lift_off_energy`
    energy_reference            -      which of the two it is: ``"fault"`` or ``"lift-off"``
    end_stop_times_s            s      first time each shoe of ``end_stop_hits`` reached its stop
    energy_runaway_time_s       s      first time the energy crossed the runaway line (``None``: never)
    max_lateral_energy_time_s   s      time of ``max_lateral_energy_j``
    face_unresolved             -      faults whose roller path the guide faces follow too coarsely
                                       (prototype: ``hoist_mj.sim.resolution``)
    ==========================  =====  ============================================================

    On the analytic model the bilateral roller spring never leaves its guide:
    a loss there is the spring in tension, where a real roller would lift off.
    :meth:`warnings` turns the events a user must hear about into one line each.
    """

    contact_losses: tuple[ContactLoss, ...]
    brief_losses: tuple[ContactLoss, ...]
    end_stop_hits: tuple[int, ...]
    energy_runaway: bool
    min_roller_force_n: float
    min_tyre_force_n: float
    max_lateral_energy_j: float
    fault_energy_scale_j: float
    end_stop_times_s: tuple[float, ...] = ()
    energy_runaway_time_s: float | None = None
    max_lateral_energy_time_s: float | None = None
    face_unresolved: tuple[str, ...] = ()
    energy_reference: str = REFERENCE_FAULT

    @property
    def contact_lost(self) -> bool:
        return bool(self.contact_losses)

    def as_dict(self) -> dict:
        """JSON-able form (the ``events`` entry of a run's meta); :meth:`from_dict` reads it back."""
        return {
            "contact_lost": self.contact_lost,
            "contact_losses": [c.as_dict() for c in self.contact_losses],
            "brief_losses": [c.as_dict() for c in self.brief_losses],
            "end_stop_hit": list(self.end_stop_hits),
            "end_stop_times_s": list(self.end_stop_times_s),
            "energy_runaway": self.energy_runaway,
            "energy_runaway_time_s": self.energy_runaway_time_s,
            "min_roller_force_n": self.min_roller_force_n,
            "min_tyre_force_n": self.min_tyre_force_n,
            "max_lateral_energy_j": self.max_lateral_energy_j,
            "max_lateral_energy_time_s": self.max_lateral_energy_time_s,
            "fault_energy_scale_j": self.fault_energy_scale_j,
            "face_unresolved": list(self.face_unresolved),
            "energy_reference": self.energy_reference,
        }

    @classmethod
    def from_dict(cls, d: dict) -> Events:
        """The record :meth:`as_dict` wrote (e.g. ``SimResult.meta["events"]``, also after a JSON round trip)."""
        def losses(key):
            return tuple(ContactLoss(int(c["shoe"]), float(c["start_s"]), float(c["end_s"]), bool(c["recovered"]))
                         for c in d.get(key, ()))

        def num(key):
            v = d.get(key)
            return float("nan") if v is None else float(v)

        def opt(key):
            v = d.get(key)
            return None if v is None else float(v)

        return cls(contact_losses=losses("contact_losses"), brief_losses=losses("brief_losses"),
                   end_stop_hits=tuple(int(s) for s in d.get("end_stop_hit", ())),
                   energy_runaway=bool(d.get("energy_runaway", False)),
                   min_roller_force_n=num("min_roller_force_n"), min_tyre_force_n=num("min_tyre_force_n"),
                   max_lateral_energy_j=num("max_lateral_energy_j"), fault_energy_scale_j=num("fault_energy_scale_j"),
                   end_stop_times_s=tuple(float(t) for t in d.get("end_stop_times_s", ())),
                   energy_runaway_time_s=opt("energy_runaway_time_s"),
                   max_lateral_energy_time_s=opt("max_lateral_energy_time_s"),
                   face_unresolved=tuple(str(w) for w in d.get("face_unresolved", ())),
                   energy_reference=str(d.get("energy_reference", REFERENCE_FAULT)))

    def warnings(self) -> list[str]:
        """One line per event a user must hear about: each names the event, the shoe and the time.

        Real contact losses (per shoe: the first, how long, how many), end-stop
        hits (per shoe, first time) and an energy runaway (when the energy
        crossed the line, its peak).  Rim bounces (``brief_losses``) are
        expected at the fault on the prototype and are not warned about.
        The text before the first ``:`` is the event's name (``contact lost``,
        ``end stop hit``, ``energy runaway``, ``guide face unresolved``).
        """
        out = []
        for shoe in SHOES:
            mine = [c for c in self.contact_losses if c.shoe == shoe]
            if not mine:
                continue
            first = mine[0]
            text = (f"{EVENT_CONTACT_LOST}: shoe {shoe} off its guide from t = {first.start:.3f} s "
                    f"for {first.duration:.3f} s")
            if not first.recovered:
                text += " (not back by the end of the run)"
            if len(mine) > 1:
                text += (f"; {len(mine)} losses, {sum(c.duration for c in mine):.3f} s off in all"
                         + ("" if mine[-1].recovered else ", the last until the end of the run"))
            out.append(text)
        times = self.end_stop_times_s if len(self.end_stop_times_s) == len(self.end_stop_hits) else (
            (None,) * len(self.end_stop_hits))
        for shoe, t in zip(self.end_stop_hits, times, strict=True):
            when = f" at t = {t:.3f} s" if t is not None else ""
            out.append(f"{EVENT_END_STOP}: shoe {shoe} buffer reached its free stroke (shoe_travel){when}")
        if self.energy_runaway:
            when = f" at t = {self.energy_runaway_time_s:.3f} s" if self.energy_runaway_time_s is not None else ""
            peak = (f", peak {self.max_lateral_energy_j:.4g} J at t = {self.max_lateral_energy_time_s:.3f} s"
                    if self.max_lateral_energy_time_s is not None else f", peak {self.max_lateral_energy_j:.4g} J")
            what = ("the fault can inject" if self.energy_reference == REFERENCE_FAULT else
                    "that lifts a roller off its guide (the faults inject less)")
            out.append(f"{EVENT_RUNAWAY}: lateral energy passed {RUNAWAY_ENERGY_FACTOR:g} x the "
                       f"{self.fault_energy_scale_j:.4g} J {what}{when}{peak} (all shoes)")
        out += [f"{EVENT_FACE}: {w}" for w in self.face_unresolved]
        return out


#: Event names, as the first word(s) of each :meth:`Events.warnings` line.
EVENT_CONTACT_LOST, EVENT_END_STOP, EVENT_RUNAWAY = "contact lost", "end stop hit", "energy runaway"
EVENT_FACE = "guide face unresolved"


def event_names(warnings: list[str]) -> list[str]:
    """The distinct event names of warning lines (:meth:`Events.warnings`), in order of first appearance."""
    return list(dict.fromkeys(w.split(":", 1)[0] for w in warnings))


def run_warnings(meta: dict) -> list[str]:
    """Warning lines of a run from its ``SimResult.meta``: its events, and MuJoCo warnings if recorded."""
    out = Events.from_dict(meta["events"]).warnings() if isinstance(meta.get("events"), dict) else []
    mj = meta.get("mujoco_warnings") or {}
    out += [f"MuJoCo warning: {name} raised {n} time(s)" for name, n in mj.items()]
    return out


def lateral_energy(sig: dict, config: Config) -> np.ndarray:
    """Lateral mechanical energy (J) about rest: kinetic + buffer springs + tyre springs.

    Kinetic: container (``m``, ``J``) and shoes (``m_r``).  Springs, as the
    quadratic form about the preloaded rest state: buffers ``k_s delta^2 / 2``
    and tyres ``k_r p^2 / 2``, where ``p`` is the change of the tyre's
    compression from rest, from the kinematics: ``p = s (x_guide - x_shoe)``
    (``s`` = +1 on guide A, -1 on B; ``x_guide`` the roller-centre envelope of
    the guide face, ``x_shoe`` the shoe's lateral displacement), floored at
    ``-preload / k_r`` where the roller is off its guide and the tyre relaxed.

    Why from the kinematics and not from the recorded contact force: on the
    prototype the contact force also carries the impacts of the roller's rim
    on its guide, whose contact is stiff by design (time constant two physics
    steps), so the peaks of that force sampled once per tick grow as the
    physics step shrinks; an energy built on them is a property of the step,
    not of the motion (a 49 mm step, same response at both steps: 4.2 kJ at
    0.5 ms and 346 kJ at 0.05 ms from the contact force; 320 J at both from
    the kinematics).
    Every term here is a position or velocity of the response, so the
    energy converges with it as the step is refined.
    """
    h = config.hoist
    floor = -h.preload / h.k_r
    guide_x, shoe_x = sig["guide_x"], sig["shoe_x"]
    compression = [np.maximum(s * (guide_x[:, j] - shoe_x[:, j]), floor) for j, s in enumerate(shoe_side_signs())]
    return (0.5 * h.m * sig["v_c"] ** 2 + 0.5 * h.J * sig["omega"] ** 2
            + 0.5 * h.m_r * _sum_of_squares(_columns(sig["shoe_v"]))
            + 0.5 * h.k_s * _sum_of_squares(_columns(sig["deflection"]))
            + 0.5 * h.k_r * _sum_of_squares(compression))


# Per-run paths work shoe by shoe on the (n, 4) signals: numpy's reductions along a length-4
# axis cost ~5x more than four 1-D passes (measured: 190 µs against 36 µs on 8001 ticks).
def _columns(x: np.ndarray) -> list[np.ndarray]:
    return [x[:, j] for j in range(x.shape[1])]


def _sum_of_squares(cols: list[np.ndarray]) -> np.ndarray:
    """Per tick, the sum of the squares of the shoes' columns, added shoe by shoe in order (the order
    numpy's ``sum(axis=1)`` adds four columns in)."""
    total = cols[0] ** 2
    for c in cols[1:]:
        total = total + c ** 2
    return total


def fault_energy_scale(config: Config) -> float:
    """Energy (J) the faults can plausibly put into the lateral motion.

    Per fault, two shoes meet it; each is pushed by the fault's largest
    roller-centre excursion ``e`` (spring energy through the tyre) and thrown
    sideways at the envelope's steepest slope times the top hoisting speed
    (kinetic energy of the shoe), once per disturbance the fault holds
    (``Fault.encounters``: one for a local fault).  Summed over the faults.
    """
    h, _, sc = config
    try:  # a pure function of the hoist and the scenario: computed once per distinct pair
        return _fault_energy_scale(h, sc)
    except TypeError:  # an unhashable part (a user's own fault kind): computed each time
        return _fault_energy_scale.__wrapped__(h, sc)


@functools.lru_cache(maxsize=256)
def _fault_energy_scale(h, sc) -> float:
    v = HoistCycle(sc).max_speed
    total = 0.0
    for prof in guide_profiles(h, sc).values():
        for (_, fault), (z0, z1) in zip(prof.faults, prof.extents()):
            z = np.linspace(z0, z1, max(3, int((z1 - z0) / (h.roller_radius / 50)) + 1))
            y, slope = prof.envelope(z)
            e = float(np.max(np.abs(y - prof.envelope(np.array([z0]))[0][0])))
            s = float(np.max(np.abs(slope)))
            total += 2.0 * fault.encounters * (0.5 * h.k_r * e ** 2 + 0.5 * h.m_r * (v * s) ** 2)
    return total


def lift_off_energy(config: Config) -> float:
    """Energy (J) that unloads one roller: its tyre's preload compression ``preload / k_r`` released,
    ``preload^2 / (2 k_r)``.

    A scale of the plant itself, there without any fault: a run holding ten
    times as much lateral energy throws its rollers off the guides, whatever
    (a controller, an actuator) put the energy in.  On the default plant 23 J,
    the energy a 0.7 mm step injects.
    """
    h = config.hoist
    return h.preload ** 2 / (2.0 * h.k_r)


def runaway_reference(config: Config) -> tuple[float, str]:
    """The energy (J) the runaway line is a multiple of, and which it is (``"fault"`` or ``"lift-off"``).

    The faults' energy (:func:`fault_energy_scale`), but never below one
    roller's lift-off energy (:func:`lift_off_energy`): without a fault, or
    with a 0-height one, the faults' energy is 0 and any motion at all would
    read as a runaway.
    """
    fault, floor = fault_energy_scale(config), lift_off_energy(config)
    return (fault, REFERENCE_FAULT) if fault >= floor else (floor, REFERENCE_LIFT_OFF)


def detect_events(sig: dict, config: Config) -> Events:
    """The :class:`Events` of a run with recorded signals ``sig`` (``hoist_mj.sim.plant.SIGNAL_UNITS``).

    Energy runaway: the lateral energy (:func:`lateral_energy`, positions and
    velocities only) exceeds ``RUNAWAY_ENERGY_FACTOR`` times the energy the
    fault can inject (:func:`fault_energy_scale`), or the energy that lifts a
    roller off when the faults inject less (:func:`runaway_reference`).  A stable run stays below
    1 x; only energy the plant or a controller adds can reach 10 x.  Neither
    side depends on the physics step, so neither does the flag.
    """
    hoist = config.hoist
    t = np.asarray(sig["t"])
    losses, brief = split_losses(contact_losses(t, sig["roller_force"]))
    travel = hoist.shoe_travel * (1 - 1e-6)
    deflection = np.abs(sig["deflection"])
    hit = np.array([(deflection[:, j] >= travel).any() for j in range(deflection.shape[1])])
    energy = lateral_energy(sig, config)
    e_ref, reference = runaway_reference(config)
    line = RUNAWAY_ENERGY_FACTOR * e_ref
    k_max = int(np.argmax(energy)) if len(energy) else None
    e_max = float(energy[k_max]) if k_max is not None else 0.0
    above = np.flatnonzero(energy > line)
    return Events(
        contact_losses=tuple(losses), brief_losses=tuple(brief),
        end_stop_hits=tuple(int(s) for s in np.array(SHOES)[hit]),
        energy_runaway=bool(above.size),
        min_roller_force_n=float(sig["roller_force"].min()),
        min_tyre_force_n=float(sig["tyre_force"].min()),
        max_lateral_energy_j=e_max, fault_energy_scale_j=e_ref,
        end_stop_times_s=tuple(float(t[np.argmax(deflection[:, j] >= travel)]) for j in np.flatnonzero(hit)),
        energy_runaway_time_s=float(t[above[0]]) if above.size else None,
        max_lateral_energy_time_s=float(t[k_max]) if k_max is not None else None, energy_reference=reference,
    )
