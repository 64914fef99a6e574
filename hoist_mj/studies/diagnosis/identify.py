"""``identify``: known faults, unknown plant: the named plant parameters fitted to a record.

The other direction of ``diagnose``.  With the faults known (a surveyed joint,
a faults file from ``diagnose``), the record is re-simulated on the analytic
model (:mod:`hoist_mj.studies.diagnosis.resimulate`: the record's motion and
currents, ideal sensors) and the named parameters of ``[hoist]`` are fitted by
``scipy.optimize.least_squares`` (trust region, in log space: every parameter
stays positive and is fitted in relative steps) to every channel of the record
at once: each channel's misfit, its mean removed, over that channel's RMS.

Uncertainty: the Gauss-Newton covariance at the optimum, ``s^2 (J^T J)^-1``,
with the residual's own variance and its samples counted as independent only
once per integrated autocorrelation time (the misfit is far from white), so
the standard errors are not flattered by the sampling rate.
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
    start = {p: float(getattr(base.hoist, p)) for p in params}
    meas = [(name, v - np.mean(v)) for name, v in _channels(record)]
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
            parts.append(((s - np.mean(s)) - m) / scales[name])
        return np.concatenate(parts)

    x0 = np.zeros(len(params))
    r0 = residual(x0)
    bound = math.log(FACTOR)
    sol = scipy.optimize.least_squares(residual, x0, bounds=(-bound, bound), diff_step=1e-4, x_scale=1.0,
                                       xtol=1e-6, ftol=1e-8, max_nfev=60)
    values = {p: start[p] * math.exp(xi) for p, xi in zip(params, sol.x)}
    fitted = _with(base, values)
    res = sol.fun
    n_eff = _effective_samples(res, len(meas))
    s2 = float(res @ res) / max(n_eff - len(params), 1)
    try:
        cov_log = np.linalg.inv(sol.jac.T @ sol.jac) * s2 * (len(res) / n_eff)
    except np.linalg.LinAlgError:
        cov_log = np.full((len(params), len(params)), np.inf)
    units = {f.name: f.metadata.get("unit", "-") for f in dataclasses.fields(HoistParams)}
    out_params = {}
    for i, p in enumerate(params):
        sig_log = math.sqrt(max(cov_log[i, i], 0.0)) if np.isfinite(cov_log[i, i]) else float("inf")
        out_params[p] = {"value": values[p], "sigma": values[p] * sig_log, "start": start[p], "unit": units[p],
                         "at_bound": bool(abs(sol.x[i]) > 0.999 * bound)}
    _, model = resimulate(record, fitted, dampers)
    _, model0 = resimulate(record, base, dampers)
    return {"params": out_params, "config": fitted, "evaluations": evaluations["n"],
            "cost_start": float(0.5 * r0 @ r0), "cost": float(sol.cost), "motion_error_m": motion_error,
            "residual": fit_report(record, model), "residual_start": fit_report(record, model0),
            "converged": bool(sol.success), "message": str(sol.message)}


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
