"""``diagnose``: a record and the plant in, the guide faults and profiles out.

The steps (docs/diagnosis.md explains each with its numbers):

1. channels: each shoe level's narrowing (strokes) and centreline (accelerations),
   :mod:`hoist_mj.studies.diagnosis.channels`;
2. the plant's scale from the two levels' agreement (``k_r`` with strokes, the
   mass without), :mod:`hoist_mj.studies.diagnosis.scale`;
3. the greedy search: the strongest change on the profile, every kind fitted
   there, the best by BIC kept and subtracted, until nothing stands out
   (:mod:`hoist_mj.studies.diagnosis.detect`, :mod:`hoist_mj.studies.diagnosis.fit`);
4. two sweeps of refits, each fault with its neighbours' contributions held;
5. the side of each fault from the sign of its centreline (with strokes);
6. open joints from the accelerometers' spikes (:mod:`hoist_mj.studies.diagnosis.gaps`);
7. the profiles and the irregularity left after the faults.
"""

from __future__ import annotations

import math

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config
from hoist_mj.model.record import Record
from hoist_mj.studies.diagnosis import detect
from hoist_mj.studies.diagnosis.channels import LEVELS, build_channels, damper_currents, slow_part
from hoist_mj.studies.diagnosis.fit import LENGTH_BOUNDS, WINDOW_MARGIN, Fitter, bic, n_params
from hoist_mj.studies.diagnosis.result import Diagnosis, FoundFault, found_from_template
from hoist_mj.studies.diagnosis.scale import estimate_scale
from hoist_mj.studies.diagnosis.templates import Template

#: Significance (fitted size over its standard error) a fault must reach to be kept.
MIN_SIGNIFICANCE = 8.0
#: Most faults searched for per 100 m of guide (a stop for a record that is all noise).
MAX_PER_100M = 40
#: Refit sweeps after the search.
REFIT_SWEEPS = 1
#: Lowest rate (Hz) at which open joints are searched for with the validated knock detector (1 kHz records).
GAP_RATE_HZ = 1000.0
#: How far (fraction) the plant's scale read from the record may be from 1 before it is doubted (a warning).
SCALE_DOUBT = {"strokes": 0.2, "accelerations": 0.3}
#: Irregularity bins (m).
IRREGULARITY_BIN = 10.0


def positions_of(record: Record, config: Config) -> np.ndarray:
    """The centre of mass's height (m) at each sample: the record's ``position_m``, else the config's cycle."""
    if record.position is not None:
        return np.asarray(record.position, dtype=float)
    return HoistCycle(config.scenario).height(record.time)


def diagnose(record: Record, config: Config, *, dampers: str = "none", use_strokes: bool = True,
             calibrate: bool = True, find_gaps: bool = True) -> Diagnosis:
    """The faults and profiles of ``record`` on the plant of ``config`` (see the module docstring).

    ``dampers``: how the dampers acted when the record has no current columns (``"none"``,
    ``"passive_off"``, ``"passive_on"``).  ``use_strokes=False`` diagnoses from the accelerations
    alone.  ``calibrate=False`` keeps the assumed plant's scale (no reading of ``k_r`` or the mass).
    """
    from threadpoolctl import threadpool_limits

    # Thousands of small products and solves: BLAS threads only add their start-up and contention.
    with threadpool_limits(limits=1, user_api="blas"):
        return _diagnose(record, config, dampers, use_strokes, calibrate, find_gaps)


def _diagnose(record: Record, config: Config, dampers: str, use_strokes: bool, calibrate: bool,
              find_gaps: bool) -> Diagnosis:
    hoist = config.hoist
    pos = positions_of(record, config)
    ch = build_channels(record, hoist, config.scenario.damper, pos, dampers=dampers, use_strokes=use_strokes)
    scale = estimate_scale(ch) if calibrate else {"r": 1.0, "se": float("nan"), "used": False}
    warnings = list(record.warnings) + _plant_warnings(record, ch, scale)
    if find_gaps and record.rate_hz < 0.99 * GAP_RATE_HZ:
        warnings.append(f"{record.source}: sampled at {record.rate_hz:.4g} Hz: open joints are found from a knock "
                        f"of 1-3 samples at {GAP_RATE_HZ:g} Hz; below that rate they may go unreported (the "
                        f"example's 30 mm joint is missed at 200 and 500 Hz); the other faults are not affected")
    scale["meaning"] = ("k_r(assumed) / k_r(record)" if ch.has_strokes else "mass(record) / mass(assumed), roughly")
    fitter = Fitter(ch, hoist.roller_radius, r=scale["r"])
    lo, hi = _stretch(ch, hoist)
    if hi - lo <= 0:
        raise ParameterError(f"{record.source}: no stretch of guide was passed by both shoe levels while moving; "
                             f"allowed a record of a moving container longer than the shoe spacing")
    found = _search(fitter, lo, hi)
    found = _refit(fitter, found, lo, hi)
    pruned = _prune(fitter, found)
    if len(pruned) < len(found):
        # A fault dropped: its neighbours refitted without it.
        gone = [t for t, _, _ in found if all(t is not u for u, _, _ in pruned)]
        near = [i for i, (t, _, _) in enumerate(pruned)
                if any(t.position - 2.0 < g.end and g.position < t.end + 2.0 for g in gone)]
        pruned = _refit(fitter, pruned, lo, hi, sweeps=1, only=near)
    found = pruned
    faults = [_report(fitter, t, side, info) for t, side, info in found]
    if find_gaps:
        from hoist_mj.studies.diagnosis.gaps import find_gaps as _gaps
        faults.extend(_gaps(record, ch, hoist, [(t, s) for t, s, _ in found], lo, hi,
                            currents=damper_currents(record, config.scenario.damper, dampers)))
    faults.sort(key=lambda f: f.position)
    profile, irregularity = _profiles(fitter, [(t, s) for t, s, _ in found], lo, hi)
    noise = {k: float(v) for k, v in fitter.sigma.items()}
    return Diagnosis(faults=faults, profile=profile, irregularity=irregularity, scale=scale,
                     has_strokes=ch.has_strokes, stretch=(lo, hi), noise=noise,
                     warnings=warnings)


def _plant_warnings(record: Record, ch, scale: dict) -> list[str]:
    """Doubts about the heights and the plant the diagnosis was given, from the record itself: the two shoe
    levels must see the same guide at the same heights, and the plant's scale must be near 1."""
    from hoist_mj.studies.diagnosis.scale import AGREE_MIN, BOUNDS, level_agreement

    out = []
    agree = level_agreement(ch)
    if agree["judged"] and agree["correlation"] < AGREE_MIN:
        where = "position_m" if record.position is not None else "the config's hoisting cycle ([scenario])"
        out.append(f"{record.source}: the two shoe levels do not see the same guide at the same heights "
                   f"(correlation {agree['correlation']:.2f} over {agree['common_m']:.0f} m, allowed >= "
                   f"{AGREE_MIN:g}): are the heights from {where} the trip's? The faults found are doubtful")
    raw = scale.get("raw")
    # Measured on the validation shafts (the plant off by 10 %): 0.89-1.12 with strokes, 0.85-1.19 without.
    doubt = SCALE_DOUBT["strokes" if ch.has_strokes else "accelerations"]
    if raw is not None and math.isfinite(raw) and (abs(raw - 1.0) > doubt):
        what = "tyre stiffness k_r" if ch.has_strokes else "mass"
        kept = "" if scale.get("used") else f" (outside {BOUNDS[0]:g}-{BOUNDS[1]:g}: not used)"
        out.append(f"{record.source}: the plant's scale read from the record is {raw:.3f}{kept}: the config's "
                   f"{what} is more than {100 * doubt:.0f} % off the trip's, or the dampers were not as assumed "
                   f"(currents, --dampers)")
    return out


def _stretch(ch, hoist) -> tuple[float, float]:
    """Heights (m) of guide passed by both levels while moving, above the upper rollers' start."""
    moving = ch.speed > 0.3
    if moving.sum() < 2:
        return 0.0, 0.0
    lo = max(ch.z["bottom"][moving].min(), ch.z["top"][moving].min(), ch.z["top"][0] + hoist.roller_radius) + 0.3
    hi = min(ch.z["bottom"][moving].max(), ch.z["top"][moving].max()) - 0.3
    return float(lo), float(hi)


def _starts(kind_stat: str, L: float, z: float, value: float) -> list[tuple[str, float, float, float]]:
    """Starting (kind, start position, length, size) to screen, from the statistic that fired at ``z`` with
    scale ``L``: each kind centred on ``z``, starting at it and ending at it (an edge statistic fires at a
    bend's or a ramp's kink as readily as at a step), over a few lengths."""
    out = [("step", z, 0.0, value)]
    lengths = {"ramp": (0.3, L, 2 * L, 4 * L), "bump": (0.2, L, 2 * L), "bend": (1.0, 1.5 * L, 3 * L, 6 * L)}
    for kind, Ls in lengths.items():
        lo, hi = LENGTH_BOUNDS[kind]
        for Lk in sorted({float(np.clip(x, lo, hi)) for x in Ls}):
            for start in (z - 0.5 * Lk, z, z - Lk):
                out.append((kind, start, Lk, value if kind in ("step", "ramp") else 1.5 * value))
    return out


def _partners(t: Template) -> list[tuple[str, float, float, float]]:
    """Starts for the kinds most easily taken for ``t``'s, with the equivalent geometry: a bump and a bend of
    the same half-width (``L_bend ~ 0.8 L_bump``), a step and a short ramp, a ramp and a bend."""
    p, L, h = t.position, t.length, t.size
    return {"bump": [("bend", p + 0.1 * L, 0.8 * L, h)],
            "bend": [("bump", p - 0.12 * L, 1.25 * L, h), ("ramp", p, L, h)],
            "step": [("ramp", p - 0.15, 0.3, h)],
            "ramp": [("step", p + 0.5 * L, 0.0, h), ("bend", p, L, h)]}.get(t.kind, [])


def _covers(t: Template, z: float, L: float) -> bool:
    """Whether template ``t`` spans the height ``z`` where a statistic of scale ``L`` fired (m)."""
    margin = max(0.5 * L, WINDOW_MARGIN)
    return t.position - margin <= z <= t.end + margin


def _screen(fitter: Fitter, starts: list, z: float, L: float, keep: int = 3) -> list[tuple[str, float, float, float]]:
    """The ``keep`` most promising kinds (their best start), each judged by its weighted RSS with only the
    amplitude fitted, on one window covering every start."""
    lo = min(zs for _, zs, _, _ in starts) - SCREEN_MARGIN
    hi = max(zs + Ls for _, zs, Ls, _ in starts) + SCREEN_MARGIN
    best: dict = {}
    for kind, zs, Ls, size in starts:
        t = Template(kind, zs, Ls, size if size else 0.005)
        res, amp, _, n = fitter.solve([(t, "A")], lo, hi, fitter.shape_channels)
        rss = float(res @ res)
        if kind not in best or rss < best[kind][0]:
            best[kind] = (rss, zs, Ls, size * float(amp[0]) if size else 0.005)
    ranked = sorted(best.items(), key=lambda kv: kv[1][0])[:keep]
    return [(k, zs, Ls, sz) for k, (_, zs, Ls, sz) in ranked]


#: Guide (m) either side of a screening window.
SCREEN_MARGIN = 0.5


def _compare(fitter: Fitter, fits: dict) -> tuple[str, dict]:
    """The best kind by BIC on one window common to every kind's fit; each kind's BIC."""
    lo = min(t.position - max(WINDOW_MARGIN, 0.5 * t.length) for t, *_ in fits.values())
    hi = max(t.end + max(WINDOW_MARGIN, 0.5 * t.length) for t, *_ in fits.values())
    corr = 7.0 * fitter.sigma_samples
    scores = {}
    for kind, (t, *_rest) in fits.items():
        res, amp, se, n = fitter.solve([(t, "A")], lo, hi, fitter.shape_channels)
        scores[kind] = bic(float(res @ res), n, n_params(kind), corr)
    best = min(scores, key=scores.get)
    return best, scores


def _kind_confidence(scores: dict, best: str) -> float:
    vals = np.array([scores[k] for k in scores])
    w = np.exp(-0.5 * np.clip(vals - scores[best], 0, 700))
    return float(1.0 / w.sum())


def _fit_candidates(fitter: Fitter, candidates: list) -> dict:
    fits = {}
    for kind, zs, Ls, size in candidates:
        try:
            fits[kind] = fitter.fit_shape(kind, zs, Ls, size)
        except (ValueError, np.linalg.LinAlgError):
            continue
    return fits


def _search(fitter: Fitter, lo: float, hi: float) -> list:
    grid = np.arange(lo, hi, detect.GRID)
    name = fitter.shape_channels[0]
    drift = name == "c"
    exclude: list = []
    found = []
    limit = max(int(MAX_PER_100M * (hi - lo) / 100.0), 5)
    for _ in range(3 * limit):
        p = detect.combined_profile(fitter, name, grid, detrend=drift)
        cand = detect.strongest(p, grid, None, exclude)
        if cand is None or cand[0] < detect.START_SIGMAS or len(found) >= limit:
            break
        score, skind, L, z, value = cand
        # The profile's scale: the centreline carries half the offset of a one-sided fault.
        value = value * (2.0 if name == "c" else 1.0)
        fits = _fit_candidates(fitter, _screen(fitter, _starts(skind, L, z, value), z, L))
        # A fit that wandered off the place that fired explains something else (background), not it.
        fits = {k: v for k, v in fits.items() if lo - 1.0 <= v[0].position <= hi + 1.0 and _covers(v[0], z, L)}
        if not fits:
            exclude.append((z - L, z + L))
            continue
        best, scores = _compare(fitter, fits)
        t, rss, se, n = fits[best]
        significance = abs(t.size) / se if se > 0 else math.inf
        if abs(t.size) < detect.MIN_SIZE or significance < MIN_SIGNIFICANCE:
            exclude.append((z - max(L, 0.2), z + max(L, 0.2)))
            continue
        side, evidence = ("A|B", 0.0)
        if fitter.ch.has_strokes:
            side, evidence = fitter.choose_side(t)
        fitter.subtract([(t, side)])
        # The residual changed: places tried before may hold a fault now that a neighbour is out of the way.
        exclude.clear()
        found.append((t, side, {"bic": scores, "kind_confidence": _kind_confidence(scores, best),
                                "significance": significance, "side_evidence": evidence, "trigger": (skind, L),
                                "runner_up": _runner_up(fits, scores, best)}))
    return found


def _runner_up(fits: dict, scores: dict, best: str):
    others = [k for k in scores if k != best]
    if not others:
        return None
    k = min(others, key=scores.get)
    t = fits[k][0]
    return (k, t.position, t.length, t.size)


def _refit(fitter: Fitter, found: list, lo: float, hi: float, sweeps: int = REFIT_SWEEPS,
           only: list[int] | None = None) -> list:
    """Refit each fault's shape (every kind screened again, the best two and its own fitted) with every other
    fault's contribution held, and its side; ``only``: the indices to refit (default all)."""
    for _ in range(sweeps):
        for i in (range(len(found)) if only is None else only):
            t, side, info = found[i]
            fitter.subtract([(t, side)], sign=-1.0)  # add it back
            # Every kind again around this fault's span (its neighbours are out of the way now).
            centre, scale = t.position + 0.5 * t.length, max(t.length, 0.2)
            screened = _screen(fitter, _starts("edge", scale, centre, t.size)
                               + [(t.kind, t.position, t.length, t.size)], centre, scale, keep=2)
            cands = {k: (k, zs, Ls, sz) for k, zs, Ls, sz in screened}
            cands[t.kind] = (t.kind, t.position, t.length, t.size)
            for start in _partners(t):  # the kinds most easily taken for this one, from its own geometry
                cands.setdefault(start[0], start)
            fits = _fit_candidates(fitter, list(cands.values()))
            fits = {k: v for k, v in fits.items() if _covers(v[0], centre, scale)}
            if not fits:
                fitter.subtract([(t, side)])
                continue
            best, scores = _compare(fitter, fits)
            new, _, se, _ = fits[best]
            side_new, evidence = (side, info.get("side_evidence", 0.0))
            if fitter.ch.has_strokes:
                side_new, evidence = fitter.choose_side(new)
            fitter.subtract([(new, side_new)])
            all_scores = dict(info["bic"])
            all_scores.update(scores)
            info = dict(info, bic=all_scores, kind_confidence=_kind_confidence(scores, best),
                        significance=abs(new.size) / se if se > 0 else math.inf, side_evidence=evidence,
                        runner_up=_runner_up(fits, scores, best) or info.get("runner_up"))
            found[i] = (new, side_new, info)
    # A refit can move two faults onto one: keep the more significant.
    keep = []
    for t, side, info in sorted(found, key=lambda f: -f[2]["significance"]):
        if any(abs(t.position - o.position) < 0.05 and side == s for o, s, _ in keep):
            fitter.subtract([(t, side)], sign=-1.0)
            continue
        keep.append((t, side, info))
    return sorted(keep, key=lambda f: f[0].position)


def _neighbours(found: list, i: int) -> list[int]:
    """Indices of the faults whose spans come within a window of fault ``i``'s."""
    t = found[i][0]
    margin = max(WINDOW_MARGIN, 0.5 * t.length) + 0.5
    lo, hi = t.position - margin, t.end + margin
    return [j for j, (o, _, _) in enumerate(found) if j != i and o.end > lo and o.position < hi]


def _prune(fitter: Fitter, found: list) -> list:
    """Drop, weakest first, every fault whose window is explained as well without it (by BIC, with its
    neighbours' amplitudes refitted) or whose refitted size falls below ``MIN_SIZE``: the leftovers of an
    early fit that a later one, or the refits, made unnecessary."""
    corr = 7.0 * fitter.sigma_samples
    found = list(found)
    while True:
        dropped = False
        for i in sorted(range(len(found)), key=lambda i: found[i][2]["significance"]):
            t, side, info = found[i]
            group = [found[j][:2] for j in _neighbours(found, i)]
            margin = max(WINDOW_MARGIN, 0.5 * t.length)
            lo = min([t.position - margin] + [o.position for o, _ in group])
            hi = max([t.end + margin] + [o.end for o, _ in group])
            fitter.subtract([(t, side), *group], sign=-1.0)
            res1, amp1, se1, n = fitter.solve([(t, side), *group], lo, hi, fitter.shape_channels)
            k_with = sum(n_params(o.kind) for o, _ in [(t, side), *group])
            b_with = bic(float(res1 @ res1), n, k_with, corr)
            if group:
                res0, *_ = fitter.solve(group, lo, hi, fitter.shape_channels)
            else:
                res0, *_ = fitter.solve([], lo, hi, fitter.shape_channels)
            b_without = bic(float(res0 @ res0), n, k_with - n_params(t.kind), corr)
            size = abs(t.size * amp1[0])
            weak = size < detect.MIN_SIZE or (se1[0] > 0 and size / (se1[0] * abs(t.size)) < MIN_SIGNIFICANCE)
            if b_without <= b_with or weak:
                fitter.subtract(group)
                del found[i]
                dropped = True
                break
            fitter.subtract([(t, side), *group])
        if not dropped:
            return found


def _report(fitter: Fitter, t: Template, side: str, info: dict) -> FoundFault:
    sig = info["significance"]
    detection = 1.0 - math.exp(-max(sig - MIN_SIGNIFICANCE * 0.5, 0.0) / 4.0)
    side_conf = 1.0
    if side in ("A", "B"):
        side_conf = 1.0 / (1.0 + math.exp(-min(info["side_evidence"] / 2.0, 50.0)))
    conf = detection * info["kind_confidence"] * side_conf
    details = {"significance": round(float(sig), 2), "kind_confidence": round(info["kind_confidence"], 4),
               "side_confidence": round(side_conf, 4)}
    return found_from_template(t, side, conf, details)


def _profiles(fitter: Fitter, found: list, lo: float, hi: float) -> tuple[dict, dict]:
    """The guides' estimated profiles along the stretch (both levels averaged) with a 1-sigma band, and the
    irregularity RMS per bin after the faults."""
    grid = np.arange(lo, hi, 0.05)
    out = {"position_m": grid}
    res = {}
    for nm in fitter.names:
        full, resid = [], []
        for lv in LEVELS:
            raw = fitter.raw(lv, nm)
            if nm == "c":
                # The twice-integrated accelerometer drifts: long waves (beyond ~v x 2 s) are not observable.
                raw = raw - slow_part(raw, detect.DRIFT_S / fitter.dt)
                rr = fitter.data[(lv, nm)]
                rr = rr - slow_part(rr, detect.DRIFT_S / fitter.dt)
            else:
                rr = fitter.data[(lv, nm)]
            full.append(detect.level_profile(fitter.z[lv], raw, fitter.speed, grid))
            resid.append(detect.level_profile(fitter.z[lv], rr, fitter.speed, grid))
        full, resid = np.vstack(full), np.vstack(resid)
        with np.errstate(invalid="ignore"):
            mean = np.nanmean(full, axis=0)
            # The two levels' disagreement at one height is the estimate's own error.
            half_diff = 0.5 * np.abs(full[0] - full[1])
        band = np.sqrt(fitter.sigma[nm] ** 2 / 2.0 + np.nan_to_num(half_diff) ** 2)
        out[nm] = mean
        out[nm + "_sigma"] = band
        res[nm] = np.nanmean(resid, axis=0)
    if "n" in out:
        out["guide_a"] = 0.5 * out["n"] + out["c"]
        out["guide_b"] = 0.5 * out["n"] - out["c"]
        out["guide_sigma"] = np.sqrt(0.25 * out["n_sigma"] ** 2 + out["c_sigma"] ** 2)
    edges = np.arange(lo, hi + IRREGULARITY_BIN, IRREGULARITY_BIN)
    irr = {"bin_m": IRREGULARITY_BIN, "start_m": edges[:-1]}
    if "n" in res:
        ga, gb = 0.5 * res["n"] + res["c"], 0.5 * res["n"] - res["c"]
        irr["guide_a_rms_m"] = _bin_rms(grid, ga, edges)
        irr["guide_b_rms_m"] = _bin_rms(grid, gb, edges)
    irr["centreline_rms_m"] = _bin_rms(grid, res["c"], edges)
    return out, irr


def _bin_rms(grid, x, edges) -> np.ndarray:
    idx = np.searchsorted(edges, grid, side="right") - 1
    out = np.full(len(edges) - 1, np.nan)
    for i in range(len(out)):
        v = x[(idx == i) & np.isfinite(x)]
        if v.size > 10:
            out[i] = float(np.sqrt(np.mean((v - v.mean()) ** 2)))
    return out


def detector(config: Config, **options):
    """The project's detector as a callable ``record -> list[FoundFault]`` (``options`` as :func:`diagnose`)."""
    def run(record: Record) -> list[FoundFault]:
        return diagnose(record, config, **options).faults
    run.__name__ = "hoist_mj_diagnose"
    return run
