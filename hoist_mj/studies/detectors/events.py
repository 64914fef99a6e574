"""Signal processing shared by the built-in detectors: events in a record, fault candidates, and their features.

Geometry.  The upper shoes sit ``l_h2`` above the container's centre of mass,
the lower ones ``l_h1`` below (the record's ``attrs["config"]`` says how far),
so at time ``t`` the upper rollers are at ``position_m + l_h2`` and the lower
ones at ``position_m - l_h1``.  A fault at height ``p`` is met twice: by the
upper pair at ``t_top(p)``, then by the lower pair at ``t_bottom(p)``, and the
container is a rigid body, so each meeting shows on both accelerometers.

Events.  Both accelerations are high-passed (4th-order Butterworth at
``HIGHPASS_HZ``, causal: a jolt shows from its first sample on, where a
forward-backward filter would ring ahead of it by a tenth of a second),
which removes the body modes (about 1 Hz) and keeps the jolts a fault
gives; each is divided by
its noise, estimated robustly as ``1.4826 * MAD`` (most of a record is quiet),
and never below ``NOISE_FLOOR``.  The detectors are made for records with
sensor noise: on a noise-free record the ringing after a jolt stays above
the threshold, and the two passes over a fault merge into one event.
An event is a run of samples where either normalised signal exceeds ``k``
(runs closer than ``MERGE_S`` are one event).

Candidates.  An event at ``t`` says "a fault at ``p_top = z_top(t)`` met by the
upper pair, or at ``p_bottom = z_bottom(t)`` met by the lower pair".  A fault
gives an event at ``t_top(p)`` and another at ``t_bottom(p)``: two events whose
hypotheses agree within ``PAIR_TOLERANCE`` are a **paired** candidate at the
upper pair's onset, ``p = z_top(t_1)``.  An event left unpaired gives two
unpaired candidates, one per hypothesis (a fault seen on one pass only; an
echo of another fault's jolt).

Features of a candidate at ``p`` (:data:`FEATURE_NAMES`), per level
``L`` in (top, bottom), in a window from ``WINDOW[0]`` to ``WINDOW[1]`` around
``t_L(p)`` (NaN when the level never reaches ``p`` inside the record):

* ``L_snr``: the largest normalised high-passed acceleration (-);
* ``L_sign``: the sign of the high-passed acceleration at that peak (-);
* ``L_p2p``: peak-to-peak raw acceleration (m/s^2);
* ``L_low``: the largest deviation of the 5 Hz low-passed acceleration from
  its value before the window, over a longer window (m/s^2; bends and ramps);
* ``L_width``: the length of shaft over which the normalised signal stays above
  half its peak (m);
* ``L_band1``..``L_band3``: log10 of the high-passed energy in 5-30, 30-120
  and 120-450 Hz (log10 of (m/s^2)^2 s);
* ``L_stroke_a``, ``L_stroke_b``: the change of the guide-A and guide-B shoe's
  stroke at that level, after against before (m: steps and ramps leave one);
* ``L_dev_a``, ``L_dev_b``: the signed largest deviation of those strokes from
  before, inside the window (m);
* ``L_current``: the mean damper current at that level in the window (A);

and ``speed`` (m/s at ``t_top``), ``paired`` (1 or 0), ``hypothesis`` (0: the
upper pair's, 1: the lower pair's), ``neighbours`` (other candidates within
2 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

HIGHPASS_HZ = 5.0
BANDS_HZ = ((5.0, 30.0), (30.0, 120.0), (120.0, 450.0))
MERGE_S = 0.03
PAIR_TOLERANCE = 0.5  # m
#: m/s^2: 0.1 mg, a twentieth of a MEMS accelerometer's noise at 1 kHz (hoist_mj.model.sensors).
NOISE_FLOOR = 1e-3
WINDOW = (-0.05, 0.25)  # s around the level's meeting time
LONG_WINDOW = (-0.1, 0.6)  # s, for the low-passed acceleration and the strokes
LEVELS = ("top", "bottom")
#: Per level, the record's acceleration column and its (guide A, guide B) shoes' stroke columns.
LEVEL_CHANNELS = {"top": ("acc_top_m_s2", "stroke_3_m", "stroke_4_m", "current_3_A", "current_4_A"),
                  "bottom": ("acc_bottom_m_s2", "stroke_1_m", "stroke_2_m", "current_1_A", "current_2_A")}
_PER_LEVEL = ("snr", "sign", "p2p", "low", "width", "band1", "band2", "band3", "stroke_a", "stroke_b", "dev_a",
              "dev_b", "current")
FEATURE_NAMES = tuple(f"{lv}_{f}" for lv in LEVELS for f in _PER_LEVEL) + ("speed", "paired", "hypothesis",
                                                                          "neighbours")


@dataclass(frozen=True)
class Candidate:
    """A place a fault may be: ``position`` (m), whether two events agree on it, which pass it was seen on."""

    position: float
    paired: bool
    hypothesis: str  # "top" or "bottom": the pair whose meeting the (first) event is taken for
    snr: float       # the larger normalised peak of its event(s)


class Prepared:
    """A record's filtered channels and geometry, computed once for its candidates and features."""

    def __init__(self, record):
        cfg = record.attrs.get("config") if hasattr(record, "attrs") else None
        if cfg is None:
            from hoist_mj.model.params import HoistParams
            l_h1, l_h2 = HoistParams().l_h1, HoistParams().l_h2
        else:
            l_h1, l_h2 = cfg.hoist.l_h1, cfg.hoist.l_h2
        self.t = np.asarray(record["time_s"], dtype=float)
        self.z = np.asarray(record["position_m"], dtype=float)
        self.dt = float(np.median(np.diff(self.t)))
        self.fs = 1.0 / self.dt
        self.z_level = {"top": self.z + l_h2, "bottom": self.z - l_h1}
        self.raw, self.hp, self.norm, self.low, self.bands, self.strokes, self.currents = {}, {}, {}, {}, {}, {}, {}
        hp = signal.butter(4, HIGHPASS_HZ, "highpass", fs=self.fs, output="sos")
        lp = signal.butter(4, HIGHPASS_HZ, "lowpass", fs=self.fs, output="sos")
        nyq = 0.5 * self.fs
        for lv, (acc, sa, sb, ca, cb) in LEVEL_CHANNELS.items():
            a = np.asarray(record[acc], dtype=float)
            self.raw[lv] = a
            self.hp[lv] = signal.sosfilt(hp, a)
            sigma = 1.4826 * np.median(np.abs(self.hp[lv] - np.median(self.hp[lv])))
            self.norm[lv] = self.hp[lv] / max(sigma, NOISE_FLOOR)
            self.low[lv] = signal.sosfiltfilt(lp, a)
            self.bands[lv] = []
            for lo, hi in BANDS_HZ:
                hi = min(hi, 0.9 * nyq)
                sos = signal.butter(4, (lo, hi), "bandpass", fs=self.fs, output="sos")
                self.bands[lv].append(signal.sosfilt(sos, a))
            self.strokes[lv] = (np.asarray(record[sa], dtype=float), np.asarray(record[sb], dtype=float))
            self.currents[lv] = 0.5 * (np.asarray(record[ca], dtype=float) + np.asarray(record[cb], dtype=float))
        self.score = np.maximum(np.abs(self.norm["top"]), np.abs(self.norm["bottom"]))

    def time_at(self, level: str, p: float) -> float | None:
        """First time (s) the ``level`` rollers reach height ``p``, or None if not inside the record."""
        z = self.z_level[level]
        if p < z[0] or p > z[-1]:
            return None
        i = int(np.searchsorted(z, p, side="left"))
        if i == 0:
            return float(self.t[0])
        z0, z1 = z[i - 1], z[i]
        frac = 0.0 if z1 == z0 else (p - z0) / (z1 - z0)
        return float(self.t[i - 1] + frac * (self.t[i] - self.t[i - 1]))

    def index(self, t: float) -> int:
        return int(np.clip(round((t - self.t[0]) / self.dt), 0, self.t.size - 1))

    def speed_at(self, t: float) -> float:
        i = self.index(t)
        j0, j1 = max(i - 5, 0), min(i + 5, self.t.size - 1)
        return float((self.z[j1] - self.z[j0]) / max(self.t[j1] - self.t[j0], self.dt))


def events(prep: Prepared, k: float) -> list[tuple[float, float]]:
    """``(onset time s, peak normalised value)`` of every event above ``k`` (module docstring)."""
    above = prep.score > k
    if not above.any():
        return []
    idx = np.flatnonzero(above)
    gap = int(round(MERGE_S / prep.dt))
    breaks = np.flatnonzero(np.diff(idx) > gap)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    return [(float(prep.t[s]), float(prep.score[s:e + 1].max())) for s, e in zip(starts, ends)]


def candidates(prep: Prepared, k: float) -> list[Candidate]:
    """The fault candidates of a record at threshold ``k`` (paired first, then the unpaired hypotheses)."""
    evs = events(prep, k)
    tops = [float(np.interp(t, prep.t, prep.z_level["top"])) for t, _ in evs]
    bots = [float(np.interp(t, prep.t, prep.z_level["bottom"])) for t, _ in evs]
    pairs = []
    for i in range(len(evs)):
        for j in range(i + 1, len(evs)):
            d = abs(tops[i] - bots[j])
            if d < PAIR_TOLERANCE:
                pairs.append((d, i, j))
    used: set[int] = set()
    out = []
    for _, i, j in sorted(pairs):
        if i in used or j in used:
            continue
        used |= {i, j}
        out.append(Candidate(tops[i], True, "top", max(evs[i][1], evs[j][1])))
    for i, (_, snr) in enumerate(evs):
        if i not in used:
            out.append(Candidate(tops[i], False, "top", snr))
            out.append(Candidate(bots[i], False, "bottom", snr))
    return sorted(out, key=lambda c: (not c.paired, c.position))


def _window(prep: Prepared, t: float, span) -> slice:
    return slice(prep.index(t + span[0]), prep.index(t + span[1]) + 1)


def features(prep: Prepared, cands: list[Candidate]) -> np.ndarray:
    """The :data:`FEATURE_NAMES` of each candidate, shape ``(len(cands), len(FEATURE_NAMES))``."""
    rows = np.full((len(cands), len(FEATURE_NAMES)), np.nan)
    positions = np.array([c.position for c in cands])
    for r, c in enumerate(cands):
        vals: list[float] = []
        for lv in LEVELS:
            t = prep.time_at(lv, c.position)
            if t is None:
                vals += [np.nan] * len(_PER_LEVEL)
                continue
            w, lw = _window(prep, t, WINDOW), _window(prep, t, LONG_WINDOW)
            before = slice(prep.index(t - 0.4), max(prep.index(t - 0.1), prep.index(t - 0.4) + 1))
            after = slice(prep.index(t + 0.3), max(prep.index(t + 0.6), prep.index(t + 0.3) + 1))
            n = prep.norm[lv][w]
            ip = int(np.argmax(np.abs(n))) if n.size else 0
            snr = float(np.abs(n[ip])) if n.size else np.nan
            half = np.abs(n) > 0.5 * snr if n.size else np.zeros(0, bool)
            width = float(half.sum() * prep.dt * prep.speed_at(t))
            low = prep.low[lv]
            low_dev = float(np.max(np.abs(low[lw] - low[before].mean()))) if low[lw].size else np.nan
            bands = [float(np.log10(np.sum(b[w] ** 2) * prep.dt + 1e-30)) for b in prep.bands[lv]]
            sa, sb = prep.strokes[lv]
            pre_a, pre_b = sa[before].mean(), sb[before].mean()
            da, db = sa[lw] - pre_a, sb[lw] - pre_b
            vals += [snr, float(np.sign(n[ip])) if n.size else np.nan, float(np.ptp(prep.raw[lv][w])), low_dev,
                     width, *bands, float(sa[after].mean() - pre_a), float(sb[after].mean() - pre_b),
                     float(da[np.argmax(np.abs(da))]), float(db[np.argmax(np.abs(db))]),
                     float(prep.currents[lv][w].mean())]
        t_top = prep.time_at("top", c.position)
        speed = prep.speed_at(t_top) if t_top is not None else prep.speed_at(prep.t[-1])
        neighbours = int(np.sum(np.abs(positions - c.position) < 2.0)) - 1
        vals += [speed, float(c.paired), 0.0 if c.hypothesis == "top" else 1.0, float(neighbours)]
        rows[r] = vals
    return rows
