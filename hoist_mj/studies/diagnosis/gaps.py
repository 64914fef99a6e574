"""Open joints (``gap``) from the accelerometers: a knock as each shoe level crosses the joint.

An open joint barely moves the face the strokes see (the roller dips
``w^2 / (8 R)`` for ``w / v``: 0.3 mm for 2 ms at 20 mm and 10 m/s, which the
buffers smooth to micrometres), but the roller's rim reverses its lateral
velocity at the joint's far edge and the container is knocked: a spike of a
few samples at 1 kHz.  A knock at one shoe reaches both accelerometers at
once, in the pattern of the container's response to a short force at that
shoe (computed from the analytic model, :func:`knock_patterns`: a knock at the
upper shoes reads ``-0.43`` as strongly at the lower accelerometer, a knock at
the lower shoes ``-1.34`` times as strongly at the upper one).  Both shoe levels
cross the joint, at their own times.  So a joint at height ``z`` shows as the
upper pattern when the upper rollers cross ``z`` and the lower pattern when the
lower rollers do; towards ``-x`` (guide A) for a joint in guide A, towards
``+x`` for guide B (the sign tells the side, with or without strokes).

Detection: each accelerometer high-passed (less its Gaussian smoothing over
``HIGHPASS_S``), summed over ``SPIKE_SAMPLES`` samples and divided by that
sum's robust spread (the accelerometer noise); projected on each crossing's
pattern; the two crossings' projections (the best within ``PAIR_TOLERANCE``
of the height) added.  A joint is reported where the sum exceeds
``THRESHOLD``, the upper crossing ``TOP_MIN`` (its shoes sit further from the
centre of mass: the stronger knock), the lower one ``LEVEL_MIN`` without being the
larger by far, and no fault already found explains
a knock there: within ``EXCLUDE`` of where that fault knocks (a step's edge, a
ramp's or a bend's kinks, a short bump's crest: :func:`knock_zones`), or with the
other shoe level in such a zone at the moment of a crossing (a knock at the
other level projects strongly on the pattern: the two are 150 degrees apart).

Width: the knock's impulse grows with the width and hardly with the speed,
``I ~ K w``, and with the damper's current (a stiffer buffer passes more of it
on); ``K`` (per crossing and damper state) is measured on isolated joints on the prototype
(``scripts/calibrate_gaps.py``, not the validation shafts), since the knock is
the rim's contact with the joint's edge, which the linear model lacks.  The
prototype itself is not converged on that contact (models/VALIDATION.md), and
the impulse scatters widely around the law: docs/diagnosis.md gives how well
widths come out.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import scipy.ndimage

from hoist_mj.studies.diagnosis.result import FoundFault, found_from_template
from hoist_mj.studies.diagnosis.templates import Template

HIGHPASS_S = 0.005
#: Least spread (m/s^2) of a spike sum the knocks are measured against: a record without sensor noise (a
#: simulation with ideal sensors) would otherwise make every ripple significant; a quarter of a MEMS
#: accelerometer's noise over three samples (0.022 m/s^2 per sample, ``SensorParams.realistic``).
SPREAD_FLOOR = 0.25 * 0.022 * 3 ** 0.5
SPIKE_SAMPLES = 3
#: Sum of the two crossings' projections (robust sigmas) a joint must reach, and each crossing's least.
THRESHOLD = 8.0
LEVEL_MIN = 2.3
#: The upper crossing (the stronger knock: its shoe sits further from the centre of mass) must reach this, and
#: the lower one may not exceed ``RATIO_MAX`` times it plus ``RATIO_SLACK`` (a knock read mostly at the lower
#: crossing is another shoe's, not a joint's).
TOP_MIN = 5.0
RATIO_MAX = 1.5
RATIO_SLACK = 2.0
#: A joint's confidence rises from 0 at this fraction of the sum gate (a joint just past the gate is not
#: certain: 0.63 at 8 sigmas) and closes on 1 with an e-folding of this many robust sigmas.
CONFIDENCE_FROM = 0.75
CONFIDENCE_SIGMAS = 2.0
#: Candidates on opposite guides this close (m) are one rattle; the stronger stands only at this ratio.
RATTLE = 0.1
ONE_SIDED = 1.2
#: Largest height difference (m) between a crossing's knock and the joint's height.
PAIR_TOLERANCE = 0.04
#: A knock within this (m) of where a found fault knocks (its edges, kinks, a short crest) is that fault's.
EXCLUDE = 0.2
#: ``impulse = K w`` per crossing (m/s per m of width) for each damper state: scripts/calibrate_gaps.py on the
#: default plant, isolated joints of 20-40 mm at 6-12 m/s on both guides, ideal sensors; the median over the
#: grid.  ``none``: no damper fitted; ``0A``/``1A``: the MR damper held at 0 A / 1 A (between them, linear in
#: the crossing shoes' effective current).  Spread (10-90 %) about +-20 % upper, +-35 % lower.
IMPULSE_PER_WIDTH = {"none": {"top": 6.08e-3, "bottom": 2.36e-3},
                     "0A": {"top": 7.52e-3, "bottom": 3.29e-3},
                     "1A": {"top": 1.50e-2, "bottom": 8.74e-3}}
#: Weights of the two crossings' widths: the upper knock is the steadier (see the calibration's spread).
WIDTH_WEIGHTS = {"top": 2.0, "bottom": 1.0}
#: Widths (m) reported are held within this range (the calibration's, widened).
WIDTH_RANGE = (0.005, 0.06)
LEVELS = ("top", "bottom")


@dataclasses.dataclass(frozen=True)
class Gates:
    """The three significance gates (robust sigmas) a joint must clear: the two crossings' sum
    (``threshold``), the upper crossing (``top_min``) and the lower one (``level_min``); the defaults are the
    module's ``THRESHOLD``, ``TOP_MIN`` and ``LEVEL_MIN`` (scripts/study_gap_gates.py varies them)."""

    threshold: float = THRESHOLD
    top_min: float = TOP_MIN
    level_min: float = LEVEL_MIN


@functools.lru_cache(maxsize=8)
def knock_patterns(hoist, dt: float) -> dict[str, np.ndarray]:
    """Per crossing level: the unit pattern ``(upper, lower)`` of the knock statistic when that level's
    roller on guide A dips (the analytic model's response to a 2 ms dip of 0.1 mm, through this module's
    high-pass and spike sum)."""
    from hoist_mj.model.statespace import N_Q, container_point_matrix, discretize, state_space

    A, B, R = state_space(hoist)
    Phi, _, Gw0, Gw1 = discretize(A, B, R, dt)
    G = container_point_matrix(hoist)
    n, k0 = int(0.4 / dt), int(0.1 / dt)
    width = max(int(round(0.002 / dt)), 1)
    out = {}
    for level, shoe in (("top", 2), ("bottom", 0)):
        W = np.zeros((n + 1, 8))
        W[k0:k0 + width, shoe] = -1e-4
        x = np.zeros(12)
        V = np.zeros((n, 4))
        for k in range(n):
            x = Phi @ x + Gw0 @ W[k] + Gw1 @ W[k + 1]
            V[k] = G @ x[N_Q:]
        acc = np.diff(V, axis=0, prepend=np.zeros((1, 4))) / dt
        s = {lv: _spike_sum(acc[:, j], dt) for lv, j in (("top", 2), ("bottom", 0))}
        window = slice(k0 - 5, k0 + width + 15)
        k = k0 - 5 + int(np.argmax(np.abs(s["top"][window]) + np.abs(s["bottom"][window])))
        p = np.array([s["top"][k], s["bottom"][k]])
        out[level] = p / np.linalg.norm(p)
    return out


def knock_zones(templates: list[Template]) -> list[tuple[float, float]]:
    """Where a found fault knocks a roller itself (m): a step's edge, a ramp's or a bend's two kinks, a bump's
    whole span (a high crest throws the rim: a rattle of knocks of both signs); each within ``EXCLUDE``.
    A bend's or a ramp's smooth middle does not knock."""
    out = []
    for t in templates:
        if t.kind == "bump":
            out.append((t.position - EXCLUDE, t.end + EXCLUDE))
            continue
        points = [t.position] if t.kind == "step" else [t.position, t.end]
        out.extend((p - EXCLUDE, p + EXCLUDE) for p in points)
    return out


def _other_level_busy(ch, k: int, other: str, spans: list[tuple[float, float]]) -> bool:
    """Whether the ``other`` level's rollers are in a found fault's knock zone at sample ``k`` (+-5 samples)."""
    z = ch.z[other][max(k - 5, 0):k + 6]
    return any(bool(np.any((z >= a0) & (z <= a1))) for a0, a1 in spans)


def _spike_sum(acc: np.ndarray, dt: float) -> np.ndarray:
    hp = acc - scipy.ndimage.gaussian_filter1d(acc, max(HIGHPASS_S / dt, 1.0), mode="nearest")
    return scipy.ndimage.uniform_filter1d(hp, SPIKE_SAMPLES, mode="nearest") * SPIKE_SAMPLES


def find_gaps(record, ch, hoist, found: list[tuple[Template, str]], lo: float, hi: float,
              currents: np.ndarray | None = None, gates: Gates | None = None) -> list[FoundFault]:
    """The open joints of ``record`` between heights ``lo`` and ``hi`` (m), given the faults already found.

    ``currents``: the dampers' effective currents (A, ``(n, 4)``), or None for no damper fitted.  ``gates``:
    the significance gates (default :class:`Gates`, the module's constants).
    """
    gates = gates or Gates()
    dt = record.dt
    sums = {"top": _spike_sum(record.acc_top - np.mean(record.acc_top), dt),
            "bottom": _spike_sum(record.acc_bottom - np.mean(record.acc_bottom), dt)}
    spread = {lv: max(1.4826 * np.median(np.abs(s - np.median(s))), SPREAD_FLOOR) for lv, s in sums.items()}
    x = np.vstack([sums["top"] / spread["top"], sums["bottom"] / spread["bottom"]])
    patterns = knock_patterns(hoist, dt)
    # Projection on each crossing's pattern for a joint in guide A (guide B: the opposite sign).
    q = {lv: patterns[lv] @ x for lv in LEVELS}
    moving = ch.speed > 1.0
    spans = knock_zones([t for t, _ in found])
    out = []
    for sign, side in ((1.0, "A"), (-1.0, "B")):
        qt, qb = sign * q["top"], sign * q["bottom"]
        zt, zb = ch.z["top"], ch.z["bottom"]
        peaks = np.flatnonzero((qt > gates.top_min) & moving & (zt > lo) & (zt < hi)
                               & (qt >= np.roll(qt, 1)) & (qt >= np.roll(qt, -1)))
        taken: list[float] = []
        for k in peaks[np.argsort(-qt[peaks])]:
            z = float(zt[k])
            if any(abs(z - t) < 0.1 for t in taken) or any(a0 <= z <= a1 for a0, a1 in spans):
                continue
            a, b = np.searchsorted(zb, z - PAIR_TOLERANCE), np.searchsorted(zb, z + PAIR_TOLERANCE)
            if b <= a:
                continue
            j = a + int(np.argmax(qb[a:b]))
            if qb[j] < gates.level_min or qt[k] + qb[j] < gates.threshold or qb[j] > RATIO_MAX * qt[k] + RATIO_SLACK:
                continue
            # A crossing while the other shoe level is at a found fault reads that fault's knock (the two
            # patterns are far from orthogonal): such a joint is not told apart.
            if _other_level_busy(ch, k, "bottom", spans) or _other_level_busy(ch, j, "top", spans):
                continue
            taken.append(z)
            impulse = {lv: sign * float(patterns[lv] @ np.array([sums["top"][i], sums["bottom"][i]])) * dt
                       for lv, i in (("top", k), ("bottom", j))}
            K = {lv: _transmission(lv, currents, i) for lv, i in (("top", k), ("bottom", j))}
            width = sum(WIDTH_WEIGHTS[lv] * impulse[lv] / K[lv] for lv in LEVELS) / sum(WIDTH_WEIGHTS.values())
            width = float(np.clip(width, *WIDTH_RANGE))
            # The knock comes at the far edge: the joint starts one width below it.
            position = 0.5 * (z + float(zb[j])) - width
            significance = float(qt[k] + qb[j])
            conf = float(1.0 - np.exp(-max(significance - CONFIDENCE_FROM * gates.threshold, 0.0)
                                      / CONFIDENCE_SIGMAS))
            out.append(found_from_template(Template("gap", position, 0.0, width), side, conf,
                                           {"significance": round(significance, 2),
                                            "knock_top_sigma": round(float(qt[k]), 2),
                                            "knock_bottom_sigma": round(float(qb[j]), 2),
                                            "width_note": "from the knock's impulse: see docs/diagnosis.md"}))
    return _one_sided(out)


def _transmission(level: str, currents: np.ndarray | None, k: int) -> float:
    """``K`` of one crossing (m/s per m): by the damper state of that level's shoes at sample ``k``."""
    if currents is None:
        return IMPULSE_PER_WIDTH["none"][level]
    shoes = (2, 3) if level == "top" else (0, 1)
    current = float(np.clip(np.mean(currents[k, list(shoes)]), 0.0, 1.0))
    k0, k1 = IMPULSE_PER_WIDTH["0A"][level], IMPULSE_PER_WIDTH["1A"][level]
    return k0 + (k1 - k0) * current


def _one_sided(found: list[FoundFault]) -> list[FoundFault]:
    """Knocks of both signs at one place are a rattle, not a joint: of two candidates on opposite guides within
    ``RATTLE`` m, the stronger is kept only if it is ``ONE_SIDED`` times the other; else neither."""
    keep = []
    for f in found:
        rivals = [g for g in found if g.side != f.side and abs(g.position + g.main_size - f.position - f.main_size)
                  < RATTLE]
        mine = f.details["significance"]
        if all(mine >= ONE_SIDED * g.details["significance"] for g in rivals):
            keep.append(f)
    return keep
