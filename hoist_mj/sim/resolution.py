"""Which faults the co-simulation's control tick cannot resolve: the warnings a prototype run carries.

Both plants see a guide fault through its roller-centre envelope once per control tick: the analytic
model samples it (first-order hold), the prototype's guide window rebuilds its boxes from it
(:mod:`hoist_mj.sim.guide_faces`: straight between the tick nodes, edges exact).  Where a fault's roller
path changes within a few ticks of travel, both plants' numbers depend on the tick; the measured limits
per kind are in ``models/VALIDATION.md``, "Guide faces in the prototype".
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.model.faults import GuideProfile
from hoist_mj.model.guide import SHOE_SIDES, guide_profiles, shoe_heights, tick_envelope
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config

#: Largest error of the roller path the window builds, as a share of the fault's own (its area under the
#: path, which sets the push the shoes get), that :func:`unresolved_faults` lets pass.
RESOLUTION_TOLERANCE = 0.05


#: Edges lower than this many times the rim's preload penetration are where the rim touches the faces on
#: both sides at once (two near-rigid contacts in parallel): measured, a 1 um step reads 0.0093 m/s^2 on
#: the prototype against 3e-5 analytic, 30 um 1.5 x, 100 um 0.96 x (penetration 67 um).
EDGE_PENETRATIONS = 2.0


def unresolved_faults(config: Config, tolerance: float = RESOLUTION_TOLERANCE,
                      penetration: float | None = None) -> list[str]:
    """The faults whose roller path the co-simulation's control tick cannot resolve, as warning lines.

    Both plants see a fault through its roller-centre envelope once per control tick: the analytic model
    samples it (first-order hold), the prototype's window rebuilds its boxes from it (straight between
    the nodes; edges exact).  A fault is reported when

    * its event (``Fault.event_length``: a step's arc over its edge, a gap's width, a bump's crest, a
      random guide's shortest crests) lasts fewer control ticks of travel than its kind needs
      (``Fault.event_ticks``, measured per kind), or
    * on a curved face, the area under the path the window builds is off the exact path's by more than
      ``tolerance`` (the push the shoes get).

    The numbers then depend on the tick; the lines say which ``control_period`` resolves them.  A 20 mm
    step into the rollers at 9 m/s (the default) lasts 8.5 ticks.  With the rim's preload ``penetration``
    (m; the prototype gives it), an edge lower than ``EDGE_PENETRATIONS`` times it is reported too: the
    prototype overstates it, and the analytic model is the one to believe there.
    """
    hoist, _, scenario = config
    R = hoist.roller_radius
    profs = guide_profiles(hoist, scenario)
    dt = scenario.control_period
    cycle = HoistCycle(scenario)
    short: list[tuple[str, float, float, float]] = []  # (label, event length, travel per tick, ticks needed)
    rough: list[str] = []

    z_cm = y_t = None
    for side in ("A", "B"):
        prof = profs[side]
        if not prof.faults:
            continue
        extents = prof.extents()
        rollers = [(k, dz) for k, (dz, s) in enumerate(zip(shoe_heights(hoist), SHOE_SIDES)) if s == side]
        for n_f, (i, f) in enumerate(prof.faults):
            label = f"faults[{i}] ({f.kind}) on guide {side}"
            z0, z1 = extents[n_f]
            if np.all(cycle.time_at(np.array([z0 - dz for _, dz in rollers])) >= scenario.duration):
                continue  # the run ends before a roller gets there
            # Travel in one tick where the rollers meet it (a trapezoid meets some faults slowly).
            times = np.clip(cycle.time_at(np.array([0.5 * (z0 + z1) - dz for _, dz in rollers])), 0.0,
                            scenario.duration)
            travel = float(np.max(cycle.speed(times))) * dt
            if travel <= 0.0:
                continue
            peak = f.peak_offset()
            event = f.event_length(R)
            if event is not None and event < f.event_ticks * travel:
                short.append((label, event, travel, f.event_ticks))
                continue
            if f.piecewise_flat:
                continue
            fl = f.feature_length()
            if fl is not None and peak is not None and peak * R / fl ** 2 < 0.5 \
                    and (travel / fl) ** 2 / 12.0 < 0.2 * tolerance:
                # Gentle against the roller (its path is the face's, curvature ~ peak / fl^2 << 1 / R) and long
                # against a tick (the straight path's area error ~ (travel / fl)^2 / 12): resolved.
                continue
            if z_cm is None:
                z_cm = cycle.height(np.arange(scenario.n_ticks + 2) * dt)
                y_t, _ = tick_envelope(hoist, scenario)
            worst = _area_error(prof, z0, z1, rollers, z_cm, y_t, R)
            if worst > tolerance:
                rough.append(f"{label}: between control ticks ({travel * 1e3:.3g} mm of travel each) the "
                             f"prototype's roller path is straight, and its area over the fault is "
                             f"{100 * worst:.0f} % off the exact path's (the analytic model samples it the same "
                             f"way): control_period <= {dt * math.sqrt(tolerance / worst):.2g} s resolves it to "
                             f"{100 * tolerance:g} %")
    low = []
    if penetration is not None:
        for side in ("A", "B"):
            for z, jump in profs[side].jumps():
                if abs(jump) < EDGE_PENETRATIONS * penetration:
                    low.append((side, z, jump))
    if low:
        side, z, jump = min(low, key=lambda e: abs(e[2]))
        names = ", ".join(f"guide {s} at {zz:g} m" for s, zz, _ in low[:4]) + (
            f" and {len(low) - 4} more" if len(low) > 4 else "")
        rough.append(f"{len(low)} edge(s) lower than {EDGE_PENETRATIONS:g} x the rims' preload penetration "
                     f"({penetration * 1e6:.3g} um), on {names}: there the rim touches the faces on both "
                     f"sides of the edge at once, and the prototype overstates it (the lowest: {jump * 1e6:.3g} um on "
                     f"guide {side} at {z:g} m); believe the analytic model there")
    return ([_short(short, dt)] if short else []) + rough


def _area_error(prof: GuideProfile, z0: float, z1: float, rollers, z_cm: np.ndarray, y_t: np.ndarray,
                R: float) -> float:
    """Largest share (over the rollers of the guide) by which the area under the straight-between-nodes
    path over ``z0 .. z1`` departs from the exact path's; ticks within reach of an edge are left out (the
    window builds edges exactly)."""
    edges = prof.edges()
    base = float(prof.envelope(np.array([z0]))[0][0])
    worst = 0.0
    for shoe, dz in rollers:
        zn = z_cm + dz
        ticks = np.nonzero((zn[1:] > z0) & (zn[:-1] < z1))[0]
        zs, ze = zn[ticks], zn[ticks + 1]
        if len(edges) and len(ticks):
            j = np.searchsorted(edges, zs)
            gap = np.minimum(np.abs(zs - edges[np.clip(j - 1, 0, len(edges) - 1)]),
                             np.abs(zs - edges[np.clip(j, 0, len(edges) - 1)]))
            keep = gap > R + np.abs(ze - zs)
            ticks, zs, ze = ticks[keep], zs[keep], ze[keep]
        if not len(ticks):
            continue
        # The exact path's area over each tick by Simpson's rule on its two halves; the built one's by the
        # trapezoid.
        q = np.array([0.25, 0.5, 0.75])
        yq, _ = prof.envelope(zs[:, None] + q[None, :] * (ze - zs)[:, None])
        y = np.column_stack([y_t[ticks, shoe], yq, y_t[ticks + 1, shoe]]) - base
        exact = (y[:, 0] + 4.0 * y[:, 1] + 2.0 * y[:, 2] + 4.0 * y[:, 3] + y[:, 4]) / 12.0 * (ze - zs)
        built = 0.5 * (y[:, 0] + y[:, 4]) * (ze - zs)
        own = float(np.sum(np.abs(exact)))
        if own > 1e-6 * (z1 - z0):  # a path that moves by less than a micrometre is no fault's
            worst = max(worst, abs(float(np.sum(exact - built))) / own)
    return worst


def _short(short: list[tuple[str, float, float, float]], dt: float) -> str:
    """One line for every fault whose roller-path event lasts too few ticks (a long shaft has many)."""
    short = sorted(short, key=lambda e: e[1] / (e[2] * e[3]))
    label, event, travel, need = short[0]
    names = ", ".join(e[0] for e in short[:4]) + (f" and {len(short) - 4} more" if len(short) > 4 else "")
    return (f"{len(short)} fault(s) too short for the control tick ({names}): the shortest, {label}, lasts "
            f"{event / travel:.3g} ticks ({event * 1e3:.3g} mm at {travel * 1e3:.3g} mm of travel a tick; allowed "
            f"{need:g}); both models see a fault once a tick, so these numbers depend on the tick: "
            f"control_period <= {dt * event / (need * travel):.2g} s resolves them all")
