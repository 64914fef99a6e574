"""``identify``: known faults, unknown plant: the named plant parameters fitted to a record.

The other direction of ``diagnose``, by two routes:

* **read directly** (a record with strokes; ``m``, ``J``, ``k_r``): the strokes give
  every buffer force (``k_s delta + c_s delta' + f_damper``), so the container's own
  equations, ``m x_c'' = F_1 - F_2 + F_3 - F_4`` and ``J theta'' = l_h2 (F_3 - F_4) -
  l_h1 (F_1 - F_2)``, give the mass and the inertia from the two accelerometers
  (both sides smoothed over ``SMOOTH_S`` alike, which keeps the equation; the
  regression of force on acceleration, reverse-regressed so the accelerometers'
  noise does not bias it); ``k_r`` comes from the two shoe levels' agreement on
  the same guide (:mod:`hoist_mj.studies.diagnosis.scale`).  No guide face enters:
  the background irregularity no faults file lists cannot pull them;
* **fitted** (the other parameters, and every one without strokes): the record is
  re-simulated on the analytic model with the known faults
  (:mod:`hoist_mj.studies.diagnosis.resimulate`: the record's motion and currents,
  ideal sensors), the directly read values held, and the named parameters fitted by
  ``scipy.optimize.least_squares`` (trust region, in log space: every parameter
  stays positive and is fitted in relative steps) to every channel at once over the
  faults' passages: each channel's misfit, its mean removed, over its RMS.

Uncertainty of a fitted value: the Gauss-Newton covariance at the optimum,
``s^2 (J^T J)^-1``, with the residual's own variance and its samples counted as
independent only once per integrated autocorrelation time (the misfit is far from
white).  Of a read value: the regression's residual spread, the same way (the mass,
the inertia), or the scale's standard error (``k_r``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.optimize

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict, config_to_dict
from hoist_mj.model.params import Config, HoistParams
from hoist_mj.model.record import ACC_BOTTOM, ACC_TOP, STROKES, Record
from hoist_mj.studies.diagnosis.resimulate import fit_report, resimulate, scenario_table

#: Parameters identify may fit (the dynamic ones; the geometry is the user's drawing).
IDENTIFIABLE = ("m", "J", "m_r", "k_r", "c_r", "k_s", "c_s")
#: Search box around the starting value: a factor either way.
FACTOR = 3.0


def parse_params(text: str) -> tuple[str, ...]:
    """``"m,k_r"`` -> ``("m", "k_r")``, refusing unknown, empty or repeated names."""
    names = [p.strip() for p in str(text).split(",")]
    if not any(names):
        raise ParameterError(f"--params {text!r} names no parameter: allowed a comma-separated list of "
                             f"{', '.join(IDENTIFIABLE)}")
    for p in names:
        if p not in IDENTIFIABLE:
            raise ParameterError(f"--params: {p!r} is not a parameter identify fits: allowed "
                                 f"{', '.join(IDENTIFIABLE)} (HoistParams fields, SI)")
    if len(set(names)) != len(names):
        raise ParameterError(f"--params {text!r} names a parameter twice")
    return tuple(names)


def _channels(rec: Record) -> list[tuple[str, np.ndarray]]:
    out = [(ACC_TOP, rec.acc_top), (ACC_BOTTOM, rec.acc_bottom)]
    if rec.strokes is not None:
        out += [(c, rec.strokes[:, i]) for i, c in enumerate(STROKES)]
    return out


def _with(config: Config, values: dict) -> Config:
    data = config_to_dict(config)
    data["hoist"].update({k: float(v) for k, v in values.items()})
    return config_from_dict(data)


def identify(record: Record, config: Config, faults: tuple, params: tuple[str, ...] = ("m", "k_r"),
             dampers: str = "none", progress=None) -> dict:
    """Fit ``params`` of ``config.hoist`` to ``record`` with ``faults`` known (see the module docstring).

    Returns ``{"params": {name: {"value", "sigma", "start", "unit"}}, "residual": {...}, "config": Config,
    "evaluations": n, ...}``; ``config`` is the fitted config (the record's motion, the faults).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _identify(record, config, faults, params, dampers, progress)


def _identify(record, config, faults, params, dampers, progress) -> dict:
    for p in params:
        if p not in IDENTIFIABLE:
            raise ParameterError(f"identify: {p!r} is not a parameter identify fits: allowed {', '.join(IDENTIFIABLE)}")
    data = config_to_dict(config)
    data["scenario"], motion_error = scenario_table(record, config, extra_s=0.0)
    data["faults"] = [f.as_table() for f in faults]
    base = config_from_dict(data)
    units = {f.name: f.metadata.get("unit", "-") for f in dataclasses.fields(HoistParams)}
    start = {p: float(getattr(base.hoist, p)) for p in params}
    read = read_directly(record, base, dampers, params) if record.strokes is not None else {}
    out_params = {p: {**v, "start": start[p], "unit": units[p], "method": "read from the record's equations",
                      "at_bound": False} for p, v in read.items()}
    held = _with(base, {p: v["value"] for p, v in read.items()}) if read else base
    fit = [p for p in params if p not in read]
    evaluations, cost0, cost, converged, message = 0, float("nan"), float("nan"), True, "nothing left to fit"
    if fit:
        values, sig, evaluations, cost0, cost, converged, message, at_bound = _fit(record, held, fit, dampers,
                                                                                   progress)
        for p in fit:
            out_params[p] = {"value": values[p], "sigma": sig[p], "start": start[p], "unit": units[p],
                             "method": "least squares on the re-simulation", "at_bound": at_bound[p]}
    fitted = _with(base, {p: out_params[p]["value"] for p in params})
    _, model = resimulate(record, fitted, dampers)
    _, model0 = resimulate(record, base, dampers)
    return {"params": {p: out_params[p] for p in params}, "config": fitted, "evaluations": evaluations,
            "cost_start": cost0, "cost": cost, "motion_error_m": motion_error,
            "residual": fit_report(record, model), "residual_start": fit_report(record, model0),
            "converged": converged, "message": message}


#: Smoothing (s) of both sides of the container's equations when the mass and inertia are read directly:
#: the equation holds through any filter applied alike, and 20 ms takes out most of the sensors' noise.
SMOOTH_S = 0.02


def read_directly(record: Record, config: Config, dampers: str, params: tuple[str, ...]) -> dict:
    """``{param: {"value", "sigma"}}`` for ``m``, ``J``, ``k_r`` among ``params`` (see the module docstring)."""
    from hoist_mj.studies.diagnosis.channels import SMOOTH_S as CHANNEL_S
    from hoist_mj.studies.diagnosis.channels import build_channels, damper_forces, smooth
    from hoist_mj.studies.diagnosis.resimulate import record_heights
    from hoist_mj.studies.diagnosis.scale import estimate_scale

    h, dt = config.hoist, record.dt
    out = {}
    if "m" in params or "J" in params:
        sig = max(CHANNEL_S / dt, 1.0)
        d, dd = smooth(record.strokes, sig), smooth(record.strokes, sig, 1, dt)
        F = h.k_s * d + h.c_s * dd + damper_forces(record, d, dd, config.scenario.damper, dampers, sig)
        span = h.l_h1 + h.l_h2
        heavy = SMOOTH_S / dt
        at = smooth(smooth(record.acc_top - record.acc_top.mean(), sig), heavy)
        ab = smooth(smooth(record.acc_bottom - record.acc_bottom.mean(), sig), heavy)
        F = smooth(F, heavy)
        equations = {"m": ((h.l_h1 * at + h.l_h2 * ab) / span, F[:, 0] - F[:, 1] + F[:, 2] - F[:, 3]),
                     "J": ((at - ab) / span, h.l_h2 * (F[:, 2] - F[:, 3]) - h.l_h1 * (F[:, 0] - F[:, 1]))}
        for p in ("m", "J"):
            if p not in params:
                continue
            acc, force = equations[p]
            value = float(force @ force) / float(acc @ force)
            res = force / value - acc
            n_eff = _effective_samples(res, 1)
            # Var(slope) = s^2 / sum(acc^2) with s^2 = RSS / n per sample, times n / n_eff for the correlation.
            sigma = value * math.sqrt(float(res @ res) / max(n_eff, 2.0) / max(float(acc @ acc), 1e-300))
            out[p] = {"value": value, "sigma": sigma}
    if "k_r" in params:
        ch = build_channels(record, h, config.scenario.damper, record_heights(record, config), dampers=dampers)
        scale = estimate_scale(ch)
        if scale["used"]:
            out["k_r"] = {"value": h.k_r / scale["r"], "sigma": h.k_r * scale["se"] / scale["r"] ** 2}
    return out


def _fit(record, base, params, dampers, progress):
    """Least squares of ``params`` on the re-simulation (see the module docstring)."""
    start = {p: float(getattr(base.hoist, p)) for p in params}
    mask = passage_mask(base, record.n)
    meas = [(name, (v - np.mean(v))[mask]) for name, v in _channels(record)]
    scales = {name: max(float(np.sqrt(np.mean(v * v))), 1e-12) for name, v in meas}
    evaluations = {"n": 0}

    def residual(x):
        values = {p: start[p] * math.exp(xi) for p, xi in zip(params, x)}
        try:
            cfg = _with(base, values)
        except ParameterError:
            return np.full(sum(len(v) for _, v in meas), 1e3)
        _, model = resimulate(record, cfg, dampers)
        evaluations["n"] += 1
        if progress:
            progress(evaluations["n"])
        parts = []
        for (name, m), (_, s) in zip(meas, _channels(model)):
            parts.append(((s - np.mean(s))[mask] - m) / scales[name])
        return np.concatenate(parts)

    x0 = np.zeros(len(params))
    r0 = residual(x0)
    bound = math.log(FACTOR)
    sol = scipy.optimize.least_squares(residual, x0, bounds=(-bound, bound), diff_step=1e-4, x_scale=1.0,
                                       xtol=1e-6, ftol=1e-8, max_nfev=60)
    values = {p: start[p] * math.exp(xi) for p, xi in zip(params, sol.x)}
    res = sol.fun
    n_eff = _effective_samples(res, len(meas))
    s2 = float(res @ res) / max(n_eff - len(params), 1)
    try:
        cov_log = np.linalg.inv(sol.jac.T @ sol.jac) * s2 * (len(res) / n_eff)
    except np.linalg.LinAlgError:
        cov_log = np.full((len(params), len(params)), np.inf)
    sigma, at_bound = {}, {}
    for i, p in enumerate(params):
        sig_log = math.sqrt(max(cov_log[i, i], 0.0)) if np.isfinite(cov_log[i, i]) else float("inf")
        sigma[p] = values[p] * sig_log
        at_bound[p] = bool(abs(sol.x[i]) > 0.999 * bound)
    return (values, sigma, evaluations["n"], float(0.5 * r0 @ r0), float(sol.cost), bool(sol.success),
            str(sol.message), at_bound)


#: The misfit is taken over each known fault's passage: from its first roller meeting it to this many seconds
#: after its last leaves (the container's sway decays over a few seconds); elsewhere the record is the
#: background irregularity no faults file knows, which would pull the plant to explain it.
AFTER_S = 2.0
BEFORE_S = 0.2


def passage_mask(config: Config, n: int) -> np.ndarray:
    """Samples (of ``n``) within the known faults' passages (see ``AFTER_S``); all if there is none."""
    from hoist_mj.model.guide import fault_times

    dt = config.scenario.control_period
    t = np.arange(n) * dt
    mask = np.zeros(n, bool)
    for t0, t1 in fault_times(config.hoist, config.scenario):
        if np.isfinite(t0):
            mask |= (t >= t0 - BEFORE_S) & (t <= (t1 if np.isfinite(t1) else t[-1]) + AFTER_S)
    return mask if mask.any() else np.ones(n, bool)


def _effective_samples(res: np.ndarray, channels: int) -> float:
    """Samples of the misfit counted once per its integrated autocorrelation time (per channel; the sum of
    the autocorrelation up to its first fall below 0.05, from an FFT)."""
    total = 0.0
    for r in np.array_split(res, channels):
        r = r - r.mean()
        n = len(r)
        if n < 4 or not np.any(r):
            total += n
            continue
        f = np.fft.rfft(r, 2 * n)
        acf = np.fft.irfft(f * np.conj(f))[:n]
        acf = acf / acf[0]
        below = np.flatnonzero(acf < 0.05)
        cut = int(below[0]) if below.size else n
        tau = 1.0 + 2.0 * float(np.sum(acf[1:cut]))
        total += n / max(tau, 1.0)
    return max(total, 2.0)
