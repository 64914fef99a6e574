"""Signal processing shared by the built-in detectors: events in a record, fault candidates, and their features.

Geometry.  The upper shoes sit ``l_h2`` above the container's centre of mass,
the lower ones ``l_h1`` below (the record's ``attrs["config"]`` says how far),
so at time ``t`` the upper rollers are at ``position_m + l_h2`` and the lower
ones at ``position_m - l_h1``.  A fault at height ``p`` is met twice: by the
upper pair at ``t_top(p)``, then by the lower pair at ``t_bottom(p)``, and the
container is a rigid body, so each meeting shows on both accelerometers.

Events.  Four channels are watched.  Both accelerations are high-passed (4th-order Butterworth at
``HIGHPASS_HZ``, causal: a jolt shows from its first sample on, where a
forward-backward filter would ring ahead of it by a tenth of a second),
which removes the body modes (about 1 Hz) and keeps the jolts a fault
gives; each is divided by
its noise, estimated robustly as ``1.4826 * MAD`` (most of a record is quiet),
and never below ``NOISE_FLOOR``.  The detectors are made for records with
sensor noise: on a noise-free record the ringing after a jolt stays above
the threshold, and the two passes over a fault merge into one event.  At
each shoe level the two strokes are summed, ``stroke_A + stroke_B``: the
container's own sway compresses one buffer as much as it extends the other,
so the sum is the gap between the two guide faces there (scaled by the
tyre's share of the compliance), and its change over ``2 GAP_DIFF_S``,
divided by its own robust noise, shows smooth faults (bends, ramps, long
bumps) that hardly jolt the accelerometers.  An event is a run of samples
where any of the four normalised signals exceeds ``k``
(runs closer than ``MERGE_S`` are one event).

Candidates.  A fault at ``p`` jolts the record at ``t_top(p)`` and again at
``t_bottom(p)``.  The **paired** candidates are where both passes together
exceed ``k`` (:func:`pair_score`: the two normalised jolts added in
quadrature, so two jolts each just under ``k`` still count), at the upper
pair's onset.  An event (one channel above ``k``) at ``t`` not explained by a
paired candidate says "a fault at ``z_top(t)`` met by the upper pair, or at
``z_bottom(t)`` met by the lower pair": two **unpaired** candidates, one per
hypothesis (a fault seen on one pass only; an echo of another fault's jolt).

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
* ``L_current``: the mean damper current at that level in the window (A; NaN without MR dampers);
* ``L_gap_snr``: the largest normalised change of the faces' gap in the window (-);
* ``L_gap_change``: the gap after against before (m: what a step or ramp leaves);
* ``L_gap_dev``: its signed largest deviation from before in the long window (m: bumps, bends);

and ``speed`` (m/s at ``t_top``), ``paired`` (1 or 0), ``hypothesis`` (0: the
upper pair's, 1: the lower pair's), ``neighbours`` (other candidates within
2 m).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy import signal

HIGHPASS_HZ = 5.0
BANDS_HZ = ((5.0, 30.0), (30.0, 120.0), (120.0, 450.0))
MERGE_S = 0.03
PAIR_TOLERANCE = 0.5  # m
#: m/s^2: 0.1 mg, a twentieth of a MEMS accelerometer's noise at 1 kHz (hoist_mj.model.sensors).
NOISE_FLOOR = 1e-3
#: m: 1 um, a tenth of the assumed stroke-sensor noise (hoist_mj.model.sensors).
STROKE_NOISE_FLOOR = 1e-6
#: s: half the span of the difference that turns the faces' gap into its change.
GAP_DIFF_S = 0.01
#: s: how far the lower pair's jolt may sit from where the upper pair's puts it.
PAIR_JITTER_S = 0.005
#: Each pass of a paired candidate shows at least this many noise levels.
PAIR_MIN = 3.0
WINDOW = (-0.05, 0.25)  # s around the level's meeting time
LONG_WINDOW = (-0.1, 0.6)  # s, for the low-passed acceleration and the strokes
LEVELS = ("top", "bottom")
#: Per level, the record's acceleration column and its (guide A, guide B) shoes' stroke columns.
LEVEL_CHANNELS = {"top": ("acc_top_m_s2", "stroke_3_m", "stroke_4_m", "current_3_A", "current_4_A"),
                  "bottom": ("acc_bottom_m_s2", "stroke_1_m", "stroke_2_m", "current_1_A", "current_2_A")}
_PER_LEVEL = ("snr", "sign", "p2p", "low", "width", "band1", "band2", "band3", "stroke_a", "stroke_b", "dev_a",
              "dev_b", "current", "gap_snr", "gap_change", "gap_dev")
FEATURE_NAMES = tuple(f"{lv}_{f}" for lv in LEVELS for f in _PER_LEVEL) + ("speed", "paired", "hypothesis",
                                                                          "neighbours")


@dataclass(frozen=True)
class Candidate:
    """A place a fault may be: ``position`` (m), whether two events agree on it, which pass it was seen on."""

    position: float
    paired: bool
    hypothesis: str  # "top" or "bottom": the pair whose meeting the (first) event is taken for
    snr: float       # the larger normalised peak of its event(s)


@functools.lru_cache(maxsize=32)
def _sos(kind: str, band, fs: float) -> np.ndarray:
    """A 4th-order Butterworth section array (designed once per band and rate)."""
    return signal.butter(4, band, kind, fs=fs, output="sos")


def _mad_sigma(x: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


class Prepared:
    """A record's filtered channels and geometry, computed once for its candidates and features."""

    def __init__(self, record):
        cfg = record.attrs.get("config") if hasattr(record, "attrs") else None
        if cfg is None:
            from hoist_mj.model.params import HoistParams
            l_h1, l_h2 = HoistParams().l_h1, HoistParams().l_h2
        else:
            l_h1, l_h2 = cfg.hoist.l_h1, cfg.hoist.l_h2
        # One conversion of the whole frame (column access copies the frame's attrs each time).
        values = record.to_numpy(dtype=float)
        col = {name: values[:, i] for i, name in enumerate(record.columns)}
        self.t = col["time_s"]
        self.z = col["position_m"]
        self.dt = float(np.median(np.diff(self.t)))
        self.fs = 1.0 / self.dt
        self.z_level = {"top": self.z + l_h2, "bottom": self.z - l_h1}
        self.raw, self.hp, self.norm, self.low, self.bands, self.strokes, self.currents = {}, {}, {}, {}, {}, {}, {}
        self.gap, self.gap_norm = {}, {}
        hp, lp = _sos("highpass", HIGHPASS_HZ, self.fs), _sos("lowpass", HIGHPASS_HZ, self.fs)
        w = max(1, int(round(GAP_DIFF_S / self.dt)))
        for lv, (acc, sa, sb, ca, cb) in LEVEL_CHANNELS.items():
            a = col[acc]
            self.raw[lv] = a
            self.hp[lv] = signal.sosfilt(hp, a)
            self.norm[lv] = self.hp[lv] / max(_mad_sigma(self.hp[lv]), NOISE_FLOOR)
            self.low[lv] = signal.sosfiltfilt(lp, a)
            self.bands[lv] = [signal.sosfilt(_sos("bandpass", (lo, min(hi, 0.45 * self.fs)), self.fs), a)
                              for lo, hi in BANDS_HZ]
            self.strokes[lv] = (col[sa], col[sb])
            # No current columns: no MR damper fitted (controller none); the feature is NaN, which the trees take.
            self.currents[lv] = 0.5 * (col[ca] + col[cb]) if ca in col else np.full(self.t.size, np.nan)
            gap = col[sa] + col[sb]  # the container's own sway cancels: the faces' gap at this level
            d = np.zeros_like(gap)
            d[w:-w] = gap[2 * w:] - gap[:-2 * w]
            self.gap[lv] = gap
            self.gap_norm[lv] = d / max(_mad_sigma(d), STROKE_NOISE_FLOOR)
        self.score = np.max([np.abs(self.norm["top"]), np.abs(self.norm["bottom"]), np.abs(self.gap_norm["top"]),
                             np.abs(self.gap_norm["bottom"])], axis=0)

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


def _runs(values: np.ndarray, k: float, dt: float) -> list[tuple[int, float]]:
    """``(onset index, peak)`` of every run of ``values > k`` (runs closer than ``MERGE_S`` are one)."""
    idx = np.flatnonzero(values > k)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > int(round(MERGE_S / dt)))
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    return [(int(s), float(values[s:e + 1].max())) for s, e in zip(starts, ends)]


def events(prep: Prepared, k: float) -> list[tuple[float, float]]:
    """``(onset time s, peak normalised value)`` of every event above ``k`` (module docstring)."""
    return [(float(prep.t[i]), peak) for i, peak in _runs(prep.score, k, prep.dt)]


def pair_score(prep: Prepared) -> np.ndarray:
    """Per sample ``i``: both passes' evidence for a fault where the upper rollers are at ``i``.

    ``sqrt(score_i^2 + score_j^2)``, ``j`` the sample at which the lower rollers
    reach the same height (the largest score within ``PAIR_JITTER_S`` of it:
    the onset of a jolt moves by a few ticks); 0 where the lower rollers never
    get there inside the record, or where either pass is below ``PAIR_MIN``
    (else one big jolt, with quiet at the other pass, would pair with
    itself as the other pair's meeting 8 m away).  Two jolts each just below
    ``k`` can still pass ``k`` together.
    """
    if getattr(prep, "_pair", None) is None:
        from scipy.ndimage import maximum_filter1d

        w = max(1, int(round(PAIR_JITTER_S / prep.dt)))
        near = maximum_filter1d(prep.score, size=2 * w + 1, mode="nearest")
        zb = prep.z_level["bottom"]
        j = np.searchsorted(zb, prep.z_level["top"], side="left")
        ok = (prep.z_level["top"] <= zb[-1]) & (prep.z_level["top"] >= zb[0])
        j = np.clip(j, 0, zb.size - 1)
        other = near[j]
        both = np.minimum(prep.score, other) >= PAIR_MIN  # one big jolt alone is not two passes
        prep._pair = np.where(ok & both, np.hypot(prep.score, other), 0.0)
    return prep._pair


def candidates(prep: Prepared, k: float) -> list[Candidate]:
    """The fault candidates of a record at threshold ``k`` (paired first, then the unpaired hypotheses).

    Paired: the runs of :func:`pair_score` above ``k``, at the upper rollers'
    height at the run's onset.  Unpaired: every event of the four channels
    (:func:`events`) taken as either pass, where no paired candidate lies
    within ``PAIR_TOLERANCE`` (echoes of a jolt met by the other pair among
    them).
    """
    zt = prep.z_level["top"]
    out = [Candidate(float(zt[i]), True, "top", peak) for i, peak in _runs(pair_score(prep), k, prep.dt)]
    paired = np.array([c.position for c in out])
    for t, snr in events(prep, k):
        for hyp in LEVELS:
            p = float(np.interp(t, prep.t, prep.z_level[hyp]))
            if paired.size == 0 or np.min(np.abs(paired - p)) >= PAIR_TOLERANCE:
                out.append(Candidate(p, False, hyp, snr))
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
            g, gn = prep.gap[lv], prep.gap_norm[lv]
            dg = g[lw] - g[before].mean()
            vals += [float(np.max(np.abs(gn[w]))), float(g[after].mean() - g[before].mean()),
                     float(dg[np.argmax(np.abs(dg))])]
        t_top = prep.time_at("top", c.position)
        speed = prep.speed_at(t_top) if t_top is not None else prep.speed_at(prep.t[-1])
        neighbours = int(np.sum(np.abs(positions - c.position) < 2.0)) - 1
        vals += [speed, float(c.paired), 0.0 if c.hypothesis == "top" else 1.0, float(neighbours)]
        rows[r] = vals
    return rows
