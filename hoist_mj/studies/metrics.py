"""Table-5 metrics and the extra figures of merit the paper did not report.

The paper's window (docs/paper.md §7): from the moment all shoes have passed the
fault -- here the moment the last roller centre leaves the last fault's envelope
(``guide.passage_time``), plus ``scenario.window_delay`` (how long after that a
shoe "has passed through" is a reading the calibration settles,
``docs/calibration.md``) -- to the end of the run.  Over the N samples there:
``RMS = sqrt(sum a^2 / N)``, ``mean = sum a / N``, ``max = max a`` (the largest
signed sample, as the paper prints it), for the container's lateral
acceleration at its centre of mass (m/s^2).
"""

from __future__ import annotations

import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.model.guide import first_contact_time, passage_time
from hoist_mj.model.params import Config
from hoist_mj.sim.signals import SimResult


def window_start(config: Config) -> float:
    """Start (s) of the post-passage window: the last roller's passage plus ``scenario.window_delay``."""
    return passage_time(config.hoist, config.scenario) + config.scenario.window_delay


def _never_passes(config: Config) -> ParameterError:
    """The error for a hoisting cycle that stops before every roller has left the faults."""
    from hoist_mj.model.motion import HoistCycle

    sc = config.scenario
    stop = HoistCycle(sc).height_at(sc.duration + 1e9)
    top = max(f.span()[1] for f in config.faults)
    return ParameterError(
        f"scenario.travel = {sc.travel!r} m is invalid: the hoisting cycle stops with the centre of mass at "
        f"{stop:g} m, before the last roller has passed the faults (the last ends at {top:g} m up the shaft), "
        "so the window after the passage never opens; allowed a travel that carries every roller past the "
        "faults (or faults below the stop)")


def window_mask(t: np.ndarray, config: Config) -> np.ndarray:
    """Samples at or after the window start (:func:`window_start`)."""
    t0 = window_start(config)
    if not np.isfinite(t0):
        raise _never_passes(config)
    mask = t >= t0 - 1e-12
    if not mask.any():
        raise ParameterError(
            f"scenario.duration = {config.scenario.duration} s is invalid: the post-passage window starts "
            f"at t = {t0:.4f} s, so the run must last longer than that")
    return mask


def check_window(config: Config) -> None:
    """Refuse, before a run, a scenario that ends before the metrics' window (:func:`window_mask`) opens."""
    window_mask(np.array([config.scenario.duration]), config)


def acceleration_metrics(t: np.ndarray, acc: np.ndarray, config: Config) -> dict:
    """RMS, mean and max (m/s^2) of ``acc`` over the post-passage window."""
    a = np.asarray(acc, dtype=float)[window_mask(np.asarray(t), config)]
    return {"rms": float(np.sqrt(np.mean(a * a))), "mean": float(np.mean(a)), "max": float(np.max(a))}


#: Length (s) of the first-impact window after the first roller's contact.
IMPACT_SPAN = 0.5


def impact(t: np.ndarray, acc: np.ndarray, config: Config, span: float = IMPACT_SPAN) -> tuple[float, float]:
    """First-impact peak |acceleration| (m/s^2), the paper's sensitivity index,
    and its delay (s) after the first roller's contact with the fault.

    The largest |a| from the first contact to ``span`` seconds after it.  0.5 s
    holds the first pair's impact (its peak comes ~25 ms after contact: the
    climb over the envelope plus a quarter period of the 15 Hz shoe modes) and
    ends before the second pair reaches the fault ((l_h1 + l_h2) / speed =
    0.89 s later at the default 9 m/s).  The delay tells which mode makes the
    peak (a shoe mode, or a swing of the ~1 Hz container).
    """
    t = np.asarray(t)
    t0 = first_contact_time(config.hoist, config.scenario)
    if not np.isfinite(t0):
        raise _never_passes(config)
    idx = np.nonzero((t >= t0) & (t <= t0 + span))[0]
    if not len(idx):
        raise ParameterError(f"scenario.duration = {config.scenario.duration} s ends before the first contact "
                         f"with the fault at t = {t0:.4f} s")
    a = np.abs(np.asarray(acc)[idx])
    k = int(np.argmax(a))
    return float(a[k]), float(t[idx[k]] - t0)


def impact_peak(t: np.ndarray, acc: np.ndarray, config: Config, span: float = IMPACT_SPAN) -> float:
    """First-impact peak |acceleration| (m/s^2): see :func:`impact`."""
    return impact(t, acc, config, span)[0]


def settling_time(t: np.ndarray, x: np.ndarray, config: Config, band: float = 0.02) -> float:
    """2 % settling time (s after the last passage) of the container displacement.

    The displacement settles towards its final value; the band is ``band``
    times its largest excursion from that value after the passage.  Returns
    ``nan`` if it has not settled by the end of the run.
    """
    t = np.asarray(t)
    mask = window_mask(t, config)
    tw, xw = t[mask], np.asarray(x)[mask]
    final = xw[-max(1, len(xw) // 20):].mean()  # last 5 % of the run
    dev = np.abs(xw - final)
    tol = band * dev.max() if dev.max() > 0 else 0.0
    outside = np.nonzero(dev > tol)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last >= len(tw) - 1:
        return float("nan")
    return float(tw[last + 1] - tw[0])


def chatter(t: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Total variation of each damper current per second (A/s), shape (4,)."""
    c = np.asarray(current, dtype=float)
    dur = float(t[-1] - t[0])
    return np.abs(np.diff(c, axis=0)).sum(axis=0) / dur


def summarize(result: SimResult, config: Config) -> dict:
    """All metrics of one run (SI units; see the module docstring)."""
    t = result.t
    out = acceleration_metrics(t, result["acc"], config)
    x = result["x_c"]
    mask = window_mask(t, config)
    out["impact_peak"], out["impact_peak_delay"] = impact(t, result["acc"], config)
    out["peak_to_peak_displacement"] = float(np.ptp(x))
    out["peak_to_peak_displacement_after_passage"] = float(np.ptp(x[mask]))
    out["settling_time"] = settling_time(t, x, config)
    if "damper_force" in result and "deflection_rate" in result:
        power = result["damper_force"] * result["deflection_rate"]  # W, > 0 when dissipating
        out["damper_energy"] = float(np.trapezoid(power.sum(axis=1), t))
        out["damper_energy_per_shoe"] = np.trapezoid(power, t, axis=0).tolist()
        out["peak_damper_force"] = float(np.max(np.abs(result["damper_force"])))
    if "deflection" in result:
        out["peak_stroke"] = float(np.max(np.abs(result["deflection"])))
    if "current" in result:
        ch = chatter(t, result["current"])
        out["chatter"] = float(ch.mean())
        out["chatter_per_shoe"] = ch.tolist()
        out["mean_current"] = float(np.mean(result["current"]))
    if "roller_force" in result:
        out["min_roller_force"] = float(np.min(result["roller_force"]))
    return out


UNITS = {
    "rms": "m/s^2", "mean": "m/s^2", "max": "m/s^2", "impact_peak": "m/s^2", "impact_peak_delay": "s",
    "peak_to_peak_displacement": "m", "peak_to_peak_displacement_after_passage": "m",
    "settling_time": "s", "damper_energy": "J", "damper_energy_per_shoe": "J",
    "peak_damper_force": "N", "peak_stroke": "m", "chatter": "A/s", "chatter_per_shoe": "A/s",
    "mean_current": "A", "min_roller_force": "N",
    "rms_reduction_pct": "%", "mean_reduction_pct": "%", "max_reduction_pct": "%",
}


#: A baseline acceleration (m/s^2) below this is zero: there is nothing to reduce.  Four orders of
#: magnitude below a MEMS accelerometer's noise (``sensors.REALISTIC_ACC_NOISE``, 0.022 m/s^2), and far
#: above what a run without fault energy gives (1e-20 to 1e-9 m/s^2 measured on both plants: rounding).
ZERO_BASELINE = 1e-6


def reduction_pct(value: float, baseline: float) -> float | None:
    """``100 (|baseline| - |value|) / |baseline|``, or ``None`` (undefined) when the baseline is zero
    (:data:`ZERO_BASELINE`): a ratio of rounding noise is no reduction."""
    b = abs(baseline)
    return float(100.0 * (b - abs(value)) / b) if b >= ZERO_BASELINE else None


def reductions(metrics: dict, baseline: dict) -> dict:
    """Reductions (%) against the baseline (``none``), as Table 5: mean compares magnitudes.

    Each is ``None`` where the baseline is zero (:func:`reduction_pct`).
    """
    return {f"{key}_reduction_pct": reduction_pct(metrics[key], baseline[key]) for key in ("rms", "mean", "max")}


def undefined_reductions_warning(baseline: dict, what: str = "the 'none' run") -> str | None:
    """The warning line when ``baseline`` makes some reduction undefined, else ``None``."""
    zero = [k for k in ("rms", "mean", "max") if abs(baseline[k]) < ZERO_BASELINE]
    if not zero:
        return None
    values = ", ".join(f"{k} {baseline[k]:.3g} m/s^2" for k in zero)
    return (f"reductions undefined: {what} has {values}, below {ZERO_BASELINE:g} m/s^2 (no fault energy: no fault, "
            "or faults of zero size): the reductions against it are n/a (null in JSON)")


def pct_text(value: float | None, width: int = 7, digits: int = 1) -> str:
    """A reduction for a table: ``-12.3%``, or ``n/a`` when undefined."""
    return f"{'n/a':>{width}s} " if value is None else f"{value:{width}.{digits}f}%"


#: The paper's Table 5 (m/s^2).
PAPER_TABLE5 = {
    "none": {"rms": 0.1682, "mean": -0.0120, "max": 0.3894},
    "fuzzy_skyhook": {"rms": 0.0886, "mean": 0.0093, "max": 0.2516},
    "pid": {"rms": 0.1106, "mean": -0.0106, "max": 0.2911},
}
