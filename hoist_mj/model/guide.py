"""The guide excitation each roller cage shoe sees, from the guides' profiles and the hoisting cycle.

Geometry and signs (docs/paper.md §2–§3).  The lateral axis ``x`` points
from guide A to guide B.  Shoes 1 and 3 run on guide A (at ``-x``), shoes 2
and 4 on guide B (at ``+x``).  A fault's offset is measured *into* the rollers
of its side, so a positive offset on side A moves the face of A by ``+y`` in
``x`` and a positive offset on side B moves the face of B by ``-y``.

A roller of radius ``R`` cannot follow a sharp edge: its centre follows the
envelope of the face (:mod:`hoist_mj.model.faults`).  The analytic model is
driven by that roller-centre path, which is what a contact model sees.  Which
kinds of fault there are is known only to :mod:`hoist_mj.model.faults`.
"""

from __future__ import annotations

import functools

import numpy as np

from hoist_mj.model.faults import Fault, GuideProfile, guide_profile, profiles
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config, HoistParams, Scenario
from hoist_mj.model.shoes import SHOE_SIDES, SIDE_SIGN, shoe_side_signs  # noqa: F401 (re-exported)


def shoe_heights(hoist: HoistParams) -> np.ndarray:
    """Height of each shoe's roller centre relative to the centre of mass (m)."""
    return np.array([-hoist.l_h1, -hoist.l_h1, hoist.l_h2, hoist.l_h2])


def guide_profiles(hoist: HoistParams, scenario: Scenario) -> dict[str, GuideProfile]:
    """The profile of guide A and of guide B for the scenario's faults."""
    return profiles(scenario.faults, hoist.roller_radius)


def _single(fault: Fault, roller_radius: float) -> GuideProfile:
    return guide_profile(fault.side, ((0, fault),), float(roller_radius))


def face_offset(z: np.ndarray, fault: Fault) -> np.ndarray:
    """Offset of the faulted guide's face into its rollers at height ``z`` (m)."""
    return fault.offset(np.asarray(z, dtype=float))


def envelope_extent(fault: Fault, roller_radius: float) -> tuple[float, float]:
    """Heights (m) of the roller centre where its path leaves and rejoins the fault-free face."""
    return _single(fault, roller_radius).extents()[0]


def roller_path(z: np.ndarray, fault: Fault, roller_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Roller-centre displacement into the roller (m) and its slope along the shaft (m/m) over one fault.

    Parameters
    ----------
    z : heights of the roller centre (m).
    fault : the guide fault.
    roller_radius : R (m).
    """
    return _single(fault, roller_radius).envelope(z)


def container_height(t: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Height of the centre of mass (m) at times ``t`` (s)."""
    return HoistCycle(scenario).height(t)


def shoe_excitation(t: np.ndarray, hoist: HoistParams, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Guide excitation ``x_ri(t)``, ``xdot_ri(t)`` of the four shoes, in lab ``x``.

    Returns two arrays of shape ``(len(t), 4)`` in m and m/s.  Upper shoes
    (3, 4) reach a fault above the container first, the lower ones later.
    At the control ticks (``t = k * control_period`` from 0) the roller paths come
    from :func:`tick_envelope`, computed once per scenario.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    cycle = HoistCycle(scenario)
    speed = scenario.speed if cycle.constant else cycle.speed(t)
    on_ticks = t.size <= scenario.n_ticks + 2 and np.array_equal(t, _tick_times(scenario)[:t.size])
    if on_ticks:
        y, slope = tick_envelope(hoist, scenario)
        y, slope = y[:t.size], slope[:t.size]
    else:
        y, slope = _envelopes(cycle.height(t), hoist, scenario)
    sign = shoe_side_signs()
    return sign * y, sign * slope * np.reshape(speed, (-1, 1))


def _tick_times(scenario: Scenario) -> np.ndarray:
    return np.arange(scenario.n_ticks + 2) * scenario.control_period


def _envelopes(z_cm: np.ndarray, hoist: HoistParams, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Each shoe's roller-centre envelope (m, into the roller) and its slope at centre heights ``z_cm``."""
    profs = guide_profiles(hoist, scenario)
    y, slope = np.zeros((z_cm.size, 4)), np.zeros((z_cm.size, 4))
    for i, (dz, side) in enumerate(zip(shoe_heights(hoist), SHOE_SIDES)):
        if profs[side].faults:
            y[:, i], slope[:, i] = profs[side].envelope(z_cm + dz)
    return y, slope


@functools.lru_cache(maxsize=4)
def tick_envelope(hoist: HoistParams, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Each shoe's roller-centre envelope (m, into the roller) and its slope (m/m) at every control tick
    ``k = 0 .. n_ticks + 1`` of the hoisting cycle: shapes ``(n_ticks + 2, 4)``, read-only.  Both plants and
    the recording read these (a long irregular guide takes a second)."""
    y, slope = _envelopes(HoistCycle(scenario).height(_tick_times(scenario)), hoist, scenario)
    y.flags.writeable = slope.flags.writeable = False
    return y, slope


def excitation_key(hoist: HoistParams, scenario: Scenario) -> tuple:
    """Everything :func:`shoe_excitation` reads, as a hashable key: two configs with equal keys see the same
    excitation.  The shoes' heights (``l_h1``, ``l_h2``), the roller radius and the whole scenario (every
    fault, the hoisting cycle, the duration and period); the rest of the hoist does not enter."""
    return hoist.l_h1, hoist.l_h2, hoist.roller_radius, scenario


def sampled_excitation(hoist: HoistParams, scenario: Scenario) -> np.ndarray:
    """The excitation of every tick and one more, ``[x_r (4), xdot_r (4)]`` per row, shape ``(n_ticks + 2, 8)``
    (m, m/s): what a plant stepping the run reads, ``w_k`` and ``w_(k+1)``."""
    t_all = np.arange(scenario.n_ticks + 2) * scenario.control_period
    return np.hstack(shoe_excitation(t_all, hoist, scenario))


def fault_times(hoist: HoistParams, scenario: Scenario) -> np.ndarray:
    """Per fault, (t_enter, t_leave) (s): the first roller centre of its guide entering the fault's
    envelope and the last one leaving it (``inf`` if the cycle never gets there; from 0 for a fault already
    under a roller at t = 0; rollers already past it do not count).  Shape ``(n_faults, 2)``."""
    cycle = HoistCycle(scenario)
    dz = shoe_heights(hoist)
    out = np.zeros((len(scenario.faults), 2))
    profs = guide_profiles(hoist, scenario)
    for side, prof in profs.items():
        on_side = np.array([s == side for s in SHOE_SIDES])
        for (i, _), (z0, z1) in zip(prof.faults, prof.extents()):
            start = (np.array([z0, z1])[None, :] - dz[on_side, None])
            # A roller already past the fault at t = 0 never meets it; one already on it, from t = 0.
            ahead = start[:, 1] > scenario.start_height
            if not ahead.any():
                out[i] = 0.0, 0.0
                continue
            times = np.maximum(cycle.time_at(start[ahead]), 0.0)
            out[i] = times[:, 0].min(), times[:, 1].max()
    return out


def first_contact_time(hoist: HoistParams, scenario: Scenario) -> float:
    """Time (s) the first roller centre enters a fault's envelope."""
    if not scenario.faults:
        return 0.0
    return float(fault_times(hoist, scenario)[:, 0].min())


def passage_time(hoist: HoistParams, scenario: Scenario) -> float:
    """Time (s) the last roller centre leaves the envelope of the last fault: metrics start here."""
    if not scenario.faults:
        return 0.0
    return float(fault_times(hoist, scenario)[:, 1].max())


def second_pair_time(config: Config) -> float:
    """Time (s) the trailing shoe pair reaches the first fault the leading pair met."""
    hoist, _, scenario = config
    t_first = first_contact_time(hoist, scenario)
    cycle = HoistCycle(scenario)
    if cycle.constant:
        return t_first + (hoist.l_h1 + hoist.l_h2) / scenario.speed
    z_lead = cycle.height(t_first) + hoist.l_h2
    return float(cycle.time_at(z_lead + hoist.l_h1))


def guide_extent(config: Config) -> tuple[float, float]:
    """Lowest and highest heights (m) the guides must cover for the run."""
    hoist, faults, scenario = config
    reach = 2.0 * hoist.roller_radius
    lo = scenario.start_height - max(hoist.l_h1, 0.5 * hoist.container_height) - reach
    hi = HoistCycle(scenario).height(scenario.duration) + max(hoist.l_h2, 0.5 * hoist.container_height) + reach
    top = max((f.span()[1] for f in faults), default=lo)
    return lo, float(max(hi, top + reach))
