"""Fitting fault templates to the channels, in time, at each shoe level: shapes, sides, kinds, the plant's scale.

The data are the channels of :mod:`hoist_mj.studies.diagnosis.channels`: per
shoe level, the narrowing ``n`` (with strokes) and the centreline ``c``, each a
true roller path through the channels' Gaussian plus noise.  A template
(:mod:`hoist_mj.studies.diagnosis.templates`) on guide A adds its path ``p`` to
``n`` and ``p/2`` to ``c``; on guide B, ``p`` and ``-p/2``.  Both levels pass
the same face, at their own times, so one template explains both.

In a window of guide around a fault, each channel of each level is modelled as
the templates' paths (sampled at that level's heights, through the same
Gaussian) times a free amplitude, plus a low-order polynomial in height (the
background irregularity's long waves and, in ``c``, the drift of the twice
integrated accelerometer).  The amplitudes and polynomials are solved by
weighted linear least squares inside every evaluation of the templates' shape
(position, length), which ``scipy.optimize.least_squares`` adjusts (variable
projection).  The kind is chosen by BIC; the side (with strokes) by which sign
of ``c`` fits; the plant's scale ``r`` (``k_r`` or ``m``, see the channels) by
linear least squares over every fault's window once the faults are known.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.ndimage
import scipy.optimize

from hoist_mj.studies.diagnosis.channels import LEVELS, Channels
from hoist_mj.studies.diagnosis.templates import HAS_LENGTH, SHAPE_KINDS, Template, initial_lengths, path

#: Coefficient of a template's path in each channel, per side.
COEFF = {"n": {"A": 1.0, "B": 1.0}, "c": {"A": 0.5, "B": -0.5}}
#: Degree of the polynomial baseline per channel (the centreline carries the double integral's drift).
BASELINE_DEGREE = {"n": 1, "c": 2}
#: Lengths (m) the fits may use: shorter than the channels resolve is a step; longer than a guide length is
#: not a local fault.
LENGTH_BOUNDS = {"ramp": (0.15, 5.0), "bump": (0.1, 2.0), "bend": (0.5, 8.0)}
#: Length of guide (m) over which a fit's residual is taken as correlated (the background irregularity's
#: shortest waves): the standard errors count one independent sample per this much guide.
CORRELATION_LENGTH = 0.3
#: Margin (m) of guide either side of a fault in its window (at least; long faults get half their length):
#: short, so that a neighbour not yet found, or the background's waves, weigh little.
WINDOW_MARGIN = 0.5
#: Windows longer than this (m) get one more degree of baseline in the narrowing.
LONG_WINDOW = 3.0


@dataclass
class Segment:
    """The samples of one level inside a window: index range and heights."""

    level: str
    start: int
    stop: int
    z: np.ndarray


@dataclass
class Fitted:
    """A fitted fault: its template, side (``"A"``, ``"B"`` or ``"A|B"``), fit quality and alternatives."""

    template: Template
    side: str
    rss: float
    n_samples: int
    amplitude_se: float
    bic: dict = field(default_factory=dict)
    side_evidence: float = 0.0
    alternatives: dict = field(default_factory=dict)

    @property
    def kind(self) -> str:
        return self.template.kind


class Fitter:
    """Holds each level's channels as residuals (data minus the faults fitted so far) and fits templates."""

    def __init__(self, ch: Channels, R: float, r: float = 1.0):
        self.ch = ch
        self.R = float(R)
        self.r = float(r)
        self.names = ("n", "c") if ch.has_strokes else ("c",)
        # Without strokes the shape comes from the centreline; with strokes from the narrowing.
        self.shape_channels = ("n",) if ch.has_strokes else ("c",)
        # The channels are smoothed over SMOOTH_S: every q-th sample carries them whole (the Gaussian is
        # down to 1e-8 at the decimated Nyquist frequency), and the fits cost q times less.
        self.q = max(int(ch.sigma // 2), 1)
        self.dt = ch.dt * self.q
        self.sigma_samples = ch.sigma / self.q
        self.z = {lv: ch.z[lv][::self.q] for lv in LEVELS}
        self.speed = ch.speed[::self.q]
        self.data = {}
        self.reset_data()
        self.sigma = {name: self._noise(name) for name in self.names}

    # ------------------------------------------------------------ data
    def raw(self, level: str, name: str, r: float | None = None) -> np.ndarray:
        """A level's channel (decimated) at the scale ``r`` (default: the fitter's)."""
        r = self.r if r is None else r
        full = self.ch.narrowing(level, r) if name == "n" else self.ch.centreline(level, r)
        return full[::self.q]

    def reset_data(self) -> None:
        self.data = {(lv, nm): self.raw(lv, nm).copy() for lv in LEVELS for nm in self.names}

    def _noise(self, name: str) -> float:
        """A robust scale (m) of a channel's content shorter than 2 m of guide (noise and background)."""
        vals = []
        for lv in LEVELS:
            x = self.data[(lv, name)]
            z = self.z[lv]
            moving = self.speed > 0.5
            if moving.sum() < 100:
                continue
            zm, xm = z[moving], x[moving]
            width = max(int(2.0 / max(np.median(np.abs(np.diff(zm))), 1e-6)), 3)
            base = scipy.ndimage.median_filter(xm, size=min(width, len(xm)), mode="nearest")
            dev = xm - base
            vals.append(1.4826 * np.median(np.abs(dev - np.median(dev))))
        return float(max(np.mean(vals) if vals else 1e-4, 1e-6))

    def segments(self, z_lo: float, z_hi: float) -> list[Segment]:
        out = []
        for lv in LEVELS:
            z = self.z[lv]
            a, b = np.searchsorted(z, z_lo, "left"), np.searchsorted(z, z_hi, "right")
            if b - a >= 8 and (z[b - 1] - z[a] > 0.5 * (z_hi - z_lo) or not math.isfinite(z_hi)):
                out.append(Segment(lv, int(a), int(b), z[a:b]))
        return out

    # ------------------------------------------------------------ models
    def smoothed_path(self, t: Template, seg: Segment) -> np.ndarray:
        p = path(t, seg.z, self.R)
        return scipy.ndimage.gaussian_filter1d(p, self.sigma_samples, mode="nearest", truncate=5.0)

    def subtract(self, templates: list[tuple[Template, str]], sign: float = 1.0) -> None:
        """Remove (``sign = -1``: add back) the templates' contributions from the residual channels."""
        for t, side in templates:
            lo, hi = t.position - 3 * self.R - 0.5, t.end + 3 * self.R + 0.5
            if t.final != 0.0:
                hi = math.inf  # a step or a ramp displaces the face for the rest of the shaft
            for seg in self.segments(lo, hi):
                p = self.smoothed_path(t, seg)
                for nm in self.names:
                    coeff = _coeff(nm, side)
                    self.data[(seg.level, nm)][seg.start:seg.stop] -= sign * coeff * p

    def solve(self, templates: list[tuple[Template, str]], z_lo: float, z_hi: float,
              names: tuple[str, ...] | None = None, free_amplitude: bool = True):
        """Weighted linear fit in a window: amplitudes of ``templates`` (sides as given; ``"A|B"`` reads as A)
        and one polynomial per level and channel.  Returns ``(residual vector, amplitudes, their standard
        errors, number of samples)``."""
        return Window(self, z_lo, z_hi, names or self.names).fit(templates, free_amplitude)

    # ------------------------------------------------------------ one fault
    def fit_shape(self, kind: str, z_guess: float, length_guess: float, size_guess: float,
                  others: list[tuple[Template, str]] = (), side: str = "A",
                  names: tuple[str, ...] | None = None) -> tuple[Template, float, float, int]:
        """Best template of ``kind`` starting at ``z_guess`` (m): ``(template, weighted RSS, amplitude s.e.,
        samples)``.

        The window is held fixed during each optimisation (a residual of fixed length), then moved to
        the result and the fit repeated, at most three times.  ``others``: templates fitted alongside
        (their amplitudes free too), e.g. a neighbour on the other guide.
        """
        names = names or self.shape_channels
        has_len = HAS_LENGTH[kind]
        lo_b, hi_b = LENGTH_BOUNDS.get(kind, (0.0, 0.0))
        size = size_guess if size_guess != 0 else 0.005
        z0, L0 = float(z_guess), float(np.clip(length_guess, lo_b, hi_b)) if has_len else 0.0
        best = None
        for _ in range(3):
            shift = 0.3 if not has_len else max(0.3, 0.5 * L0)
            L_hi = min(hi_b, 1.5 * L0 + 0.5) if has_len else 0.0
            pad = max(WINDOW_MARGIN, 0.5 * L0) + shift
            lo_w, hi_w = z0 - pad, z0 + (L_hi if has_len else 0.0) + pad

            # The unknowns are the start's offset from z0 and the length, both in metres near zero or
            # one: least_squares takes its difference steps relative to them (1 mm here), not to the
            # height up the shaft (which would make them tens of centimetres).
            def templ(x, size=size, z0=z0):
                L = float(np.clip(x[1], lo_b, hi_b)) if has_len else 0.0
                return Template(kind, z0 + float(x[0]), L, size)

            window = Window(self, lo_w, hi_w, names)

            def residual(x, templ=templ, window=window):
                res, *_ = window.fit([(templ(x), side), *others])
                return res

            lb = [-shift, lo_b] if has_len else [-shift]
            ub = [shift, L_hi] if has_len else [shift]
            x0 = np.clip([0.0, L0] if has_len else [0.0], np.array(lb) + 1e-6, np.array(ub) - 1e-6)
            sol = scipy.optimize.least_squares(residual, x0, bounds=(lb, ub), diff_step=1e-3, x_scale="jac",
                                               xtol=1e-4, ftol=1e-5, max_nfev=30)
            t = templ(sol.x)
            # The size, its error and the RSS from the template's own window (a tight one: a neighbour not
            # yet found weighs little there).
            lo_t, hi_t = self.window(t)
            res, amp, se, nrows = self.solve([(t, side), *others], lo_t, hi_t, names)
            new_size = size * float(amp[0])
            best = (Template(kind, t.position, t.length, new_size), float(res @ res), float(se[0] * abs(size)), nrows)
            moved = abs(t.position - z0) > 0.8 * shift or (has_len and t.length > 0.95 * L_hi < hi_b)
            settled = abs(new_size - size) < 0.02 * abs(size)
            if (settled and not moved) or new_size == 0:
                break
            # The path is not linear in the size for a step (its arc) or a sharp bump: refit at the new size.
            size, z0, L0 = new_size, t.position, t.length
        return best

    @staticmethod
    def window(t: Template) -> tuple[float, float]:
        """A template's own window (m): its span and a margin either side."""
        margin = max(WINDOW_MARGIN, 0.5 * t.length)
        return t.position - margin, t.end + margin

    def choose_side(self, t: Template, others: list[tuple[Template, str]] = ()) -> tuple[str, float]:
        """With strokes: the side whose sign of the centreline fits, and the evidence (weighted RSS difference)."""
        lo, hi = self.window(t)
        rss = {}
        for side in ("A", "B"):
            res, *_ = self.solve([(t, side), *others], lo, hi, ("c",), free_amplitude=False)
            rss[side] = float(res @ res)
        side = "A" if rss["A"] <= rss["B"] else "B"
        return side, abs(rss["A"] - rss["B"])


class Window:
    """One window of guide, ``z_lo`` to ``z_hi`` (m): each level's data in the channels ``names`` and their
    polynomial baselines, set up once so that every trial of a template's shape costs one column.

    The baselines are projected out beforehand, block by block (each level and channel has its own
    polynomial: an orthonormal basis of its columns): a template's amplitude is then the least-squares
    coefficient of its projected column, exactly the joint fit's.
    """

    def __init__(self, fitter: Fitter, z_lo: float, z_hi: float, names: tuple[str, ...]):
        self.fitter, self.names = fitter, names
        self.segs = fitter.segments(z_lo, z_hi)
        mid, half = 0.5 * (z_lo + z_hi), max(0.5 * (z_hi - z_lo), 1e-9)
        self.blocks = []  # (segment index, name, row slice, weight, orthonormal baseline basis)
        ys, row, self.n_poly = [], 0, 0
        for k, seg in enumerate(self.segs):
            u = (seg.z - mid) / half
            n = seg.stop - seg.start
            for nm in names:
                w = 1.0 / fitter.sigma[nm]
                deg = _degree(nm, z_hi - z_lo)
                Q, _ = np.linalg.qr(np.vander(u, deg + 1, increasing=True))
                y = w * fitter.data[(seg.level, nm)][seg.start:seg.stop]
                ys.append(y - Q @ (Q.T @ y))
                self.blocks.append((k, nm, slice(row, row + n), w, Q))
                row += n
                self.n_poly += deg + 1
        self.rows = row
        self.y_perp = np.concatenate(ys) if ys else np.zeros(0)
        guide = sum(float(seg.z[-1] - seg.z[0]) for seg in self.segs) * len(names)
        per_sample = max(guide / max(self.rows, 1), 1e-9)
        self.inflate = max(CORRELATION_LENGTH / per_sample, 1.0)

    def projected_columns(self, templates: list[tuple[Template, str]]) -> np.ndarray:
        """The templates' weighted columns with every block's baseline projected out."""
        C = np.zeros((self.rows, len(templates)))
        for j, (t, side) in enumerate(templates):
            paths = {}
            for k, nm, rows, w, Q in self.blocks:
                if k not in paths:
                    paths[k] = self.fitter.smoothed_path(t, self.segs[k])
                c = (w * _coeff(nm, side)) * paths[k]
                C[rows, j] = c - Q @ (Q.T @ c)
        return C

    def fit(self, templates: list[tuple[Template, str]], free_amplitude: bool = True):
        """``(residual vector, amplitudes, their standard errors, number of samples)`` (see ``Fitter.solve``)."""
        n_t = len(templates)
        if not self.rows:
            return np.zeros(1), np.zeros(n_t), np.full(n_t, np.inf), 0
        if n_t == 0:
            return self.y_perp, np.zeros(0), np.zeros(0), self.rows
        C = self.projected_columns(templates)
        if not free_amplitude:
            return self.y_perp - C.sum(axis=1), np.ones(n_t), np.zeros(n_t), self.rows
        G = C.T @ C
        G[np.diag_indices_from(G)] += 1e-300
        try:
            inv = np.linalg.inv(G)
        except np.linalg.LinAlgError:
            inv = np.linalg.pinv(G)
        amp = inv @ (C.T @ self.y_perp)
        res = self.y_perp - C @ amp
        # Standard errors scaled by the fit's own residual (noise and background alike), with the samples
        # correlated over CORRELATION_LENGTH of guide.
        s2 = float(res @ res) / max(self.rows - n_t - self.n_poly, 1)
        se = np.sqrt(np.clip(np.diag(inv) * s2 * self.inflate, 0, None))
        return res, amp, se, self.rows


def _degree(name: str, window: float) -> int:
    """Baseline degree of channel ``name`` over a window of ``window`` m."""
    return BASELINE_DEGREE[name] + (1 if name == "n" and window > LONG_WINDOW else 0)


def _coeff(name: str, side: str) -> float:
    return COEFF[name]["A" if side == "A|B" else side]


def bic(rss: float, n: int, k: int, corr: float) -> float:
    """BIC of a Gaussian fit: ``n`` samples correlated over ``corr`` samples, ``k`` parameters."""
    n_eff = max(n / max(corr, 1.0), k + 2)
    return n_eff * math.log(max(rss / max(n, 1), 1e-300)) + k * math.log(n_eff)


def n_params(kind: str) -> int:
    return 3 if HAS_LENGTH[kind] else 2


def fit_kinds(fitter: Fitter, z_guess: float, length_guess: float, size_guess: float,
              kinds: tuple[str, ...] = SHAPE_KINDS) -> dict[str, tuple[Template, float, float, int]]:
    """Each kind's best fit near ``z_guess`` (m), from a few starting lengths."""
    out = {}
    for kind in kinds:
        best = None
        for L0 in initial_lengths(kind) if HAS_LENGTH[kind] else (0.0,):
            L = L0 if length_guess <= 0 else float(np.clip(length_guess, *LENGTH_BOUNDS.get(kind, (0.05, 10.0))))
            zg = z_guess - 0.5 * L if HAS_LENGTH[kind] else z_guess
            try:
                cand = fitter.fit_shape(kind, zg, L, size_guess)
            except (ValueError, np.linalg.LinAlgError):
                continue
            if best is None or cand[1] / max(cand[3], 1) < best[1] / max(best[3], 1):
                best = cand
            if length_guess > 0:
                break
        if best is not None:
            out[kind] = best
    return out
