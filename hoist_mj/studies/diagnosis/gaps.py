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
``THRESHOLD`` (each crossing ``LEVEL_MIN``) and no fault already found explains
a knock there: within ``EXCLUDE`` of its span (a step's edge, a sharp crest,
a ramp's kink knock too), or with the other shoe level on such a span at the
moment of a crossing (a knock at the other level projects strongly on the
pattern: the two are 150 degrees apart).

Width: the knock's impulse grows with the width and hardly with the speed,
``I ~ K w``; ``K`` (per crossing) is measured on isolated joints on the prototype
(``scripts/calibrate_gaps.py``, not the validation shafts), since the knock is
the rim's contact with the joint's edge, which the linear model lacks.  The
prototype itself is not converged on that contact (models/VALIDATION.md), and
the impulse scatters widely around the law: docs/diagnosis.md gives how well
widths come out.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.ndimage

from hoist_mj.studies.diagnosis.result import FoundFault, found_from_template
from hoist_mj.studies.diagnosis.templates import Template

HIGHPASS_S = 0.005
SPIKE_SAMPLES = 3
#: Sum of the two crossings' projections (robust sigmas) a joint must reach, and each crossing's least.
THRESHOLD = 8.0
LEVEL_MIN = 2.5
#: Largest height difference (m) between a crossing's knock and the joint's height.
PAIR_TOLERANCE = 0.02
#: A knock within this (m) of the span of a fault already found is that fault's.
EXCLUDE = 0.3
#: ``impulse = K w`` per crossing (m/s per m of width): scripts/calibrate_gaps.py on the default plant,
#: isolated joints of 20-40 mm at 6-12 m/s on both guides, no control, ideal sensors; the median over the
#: grid (10-90 %: upper 5.6e-3-8.2e-3, lower 1.5e-3-3.8e-3).
IMPULSE_PER_WIDTH = {"top": 6.1e-3, "bottom": 2.4e-3}
#: Weights of the two crossings' widths: the upper knock is the steadier (see the calibration's spread).
WIDTH_WEIGHTS = {"top": 2.0, "bottom": 1.0}
#: Widths (m) reported are held within this range (the calibration's, widened).
WIDTH_RANGE = (0.005, 0.06)
LEVELS = ("top", "bottom")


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


def _other_level_busy(ch, k: int, other: str, spans: list[tuple[float, float]]) -> bool:
    """Whether the ``other`` level's rollers are within a found fault's span at sample ``k`` (+-5 samples)."""
    z = ch.z[other][max(k - 5, 0):k + 6]
    return any(bool(np.any((z >= a0) & (z <= a1))) for a0, a1 in spans)


def _spike_sum(acc: np.ndarray, dt: float) -> np.ndarray:
    hp = acc - scipy.ndimage.gaussian_filter1d(acc, max(HIGHPASS_S / dt, 1.0), mode="nearest")
    return scipy.ndimage.uniform_filter1d(hp, SPIKE_SAMPLES, mode="nearest") * SPIKE_SAMPLES


def find_gaps(record, ch, hoist, found: list[tuple[Template, str]], lo: float, hi: float) -> list[FoundFault]:
    """The open joints of ``record`` between heights ``lo`` and ``hi`` (m), given the faults already found."""
    dt = record.dt
    sums = {"top": _spike_sum(record.acc_top - np.mean(record.acc_top), dt),
            "bottom": _spike_sum(record.acc_bottom - np.mean(record.acc_bottom), dt)}
    spread = {lv: max(1.4826 * np.median(np.abs(s - np.median(s))), 1e-12) for lv, s in sums.items()}
    x = np.vstack([sums["top"] / spread["top"], sums["bottom"] / spread["bottom"]])
    patterns = knock_patterns(hoist, dt)
    # Projection on each crossing's pattern for a joint in guide A (guide B: the opposite sign).
    q = {lv: patterns[lv] @ x for lv in LEVELS}
    moving = ch.speed > 1.0
    spans = [(t.position - EXCLUDE, t.end + EXCLUDE) for t, _ in found]
    out = []
    for sign, side in ((1.0, "A"), (-1.0, "B")):
        qt, qb = sign * q["top"], sign * q["bottom"]
        zt, zb = ch.z["top"], ch.z["bottom"]
        peaks = np.flatnonzero((qt > LEVEL_MIN) & moving & (zt > lo) & (zt < hi)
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
            if qb[j] < LEVEL_MIN or qt[k] + qb[j] < THRESHOLD:
                continue
            # A crossing while the other shoe level is at a found fault reads that fault's knock (the two
            # patterns are far from orthogonal): such a joint is not told apart.
            if _other_level_busy(ch, k, "bottom", spans) or _other_level_busy(ch, j, "top", spans):
                continue
            taken.append(z)
            impulse = {lv: sign * float(patterns[lv] @ np.array([sums["top"][i], sums["bottom"][i]])) * dt
                       for lv, i in (("top", k), ("bottom", j))}
            width = sum(WIDTH_WEIGHTS[lv] * impulse[lv] / IMPULSE_PER_WIDTH[lv] for lv in LEVELS) / sum(
                WIDTH_WEIGHTS.values())
            width = float(np.clip(width, *WIDTH_RANGE))
            # The knock comes at the far edge: the joint starts one width below it.
            position = 0.5 * (z + float(zb[j])) - width
            significance = float(qt[k] + qb[j])
            conf = float(1.0 - np.exp(-max(significance - 0.75 * THRESHOLD, 0.0) / 2.0))
            out.append(found_from_template(Template("gap", position, 0.0, width), side, conf,
                                           {"significance": round(significance, 2),
                                            "knock_top_sigma": round(float(qt[k]), 2),
                                            "knock_bottom_sigma": round(float(qb[j]), 2),
                                            "width_note": "from the knock's impulse: see docs/diagnosis.md"}))
    return out
