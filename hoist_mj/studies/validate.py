"""Cross-check of the MuJoCo prototype against the analytic model (paper Figs 6-7).

Both models run the same scenario with no damper force; the container's
lateral displacement and acceleration at the centre of mass are compared by

* ``nrmse``: RMS of (prototype - analytic) / RMS of analytic, whole run;
* ``peak_error``: relative error of the first-impact peak, ``max |signal|``
  from the first roller meeting the fault until the second pair meets it;
* ``freq_analytic_hz`` / ``freq_prototype_hz``: dominant frequency of the free
  response after every shoe has passed the fault, about its new mean (Hann
  window, 64x zero padding, parabolic interpolation of the log magnitude:
  resolution far below the 1/duration FFT bin).

Targets: displacement NRMSE <= 2 %, acceleration NRMSE <= 5 %,
frequencies within 1 %, first-impact peaks within 10 %.

Without fault energy (no fault, or faults of zero size) the analytic response
is zero (below ``ZERO``): the relative errors are undefined (``None``, "n/a")
and said so in a warning; the check is then that the prototype stays at rest
too (its peak below the same floor).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hoist_mj.io_safe import write_json
from hoist_mj.model.config_io import config_to_dict
from hoist_mj.model.guide import first_contact_time, passage_time, second_pair_time
from hoist_mj.model.params import Config
from hoist_mj.sim import analytic as analytic_model
from hoist_mj.sim import prototype
from hoist_mj.sim.events import run_warnings
from hoist_mj.studies.metrics import ZERO_BASELINE, check_window

TARGETS = {
    "displacement": {"nrmse": 0.02, "peak_error": 0.10, "freq_error": 0.01},
    "acceleration": {"nrmse": 0.05, "peak_error": 0.10, "freq_error": 0.01},
}
SIGNALS = {"displacement": ("x_c", "m"), "acceleration": ("acc", "m/s^2")}
ZERO_PAD = 64
#: A response below this is zero (rounding, no excitation): per signal, in its unit.  The acceleration's is
#: the reductions' (``metrics.ZERO_BASELINE``); a nanometre is far below any guide survey's resolution (0.1 mm).
ZERO = {"displacement": 1e-9, "acceleration": ZERO_BASELINE}


def nrmse(test: np.ndarray, ref: np.ndarray, zero: float = 0.0) -> float | None:
    """RMS of ``test - ref`` over RMS of ``ref`` (dimensionless); ``None`` when that RMS is below ``zero``."""
    ref_rms = np.sqrt(np.mean(ref ** 2))
    return float(np.sqrt(np.mean((test - ref) ** 2)) / ref_rms) if ref_rms > zero else None


def dominant_frequency(x: np.ndarray, dt: float, f_min: float = 0.1) -> float:
    """Frequency (Hz) of the largest spectral peak above ``f_min``.

    Mean removed, Hann window, zero padding to ``ZERO_PAD`` times the length,
    then a parabola through the log magnitudes of the peak bin and its two
    neighbours.
    """
    x = np.asarray(x, float) - np.mean(x)
    n = len(x)
    nfft = 1 << int(np.ceil(np.log2(ZERO_PAD * n)))
    mag = np.abs(np.fft.rfft(x * np.hanning(n), nfft))
    freqs = np.fft.rfftfreq(nfft, dt)
    mag[freqs < f_min] = 0.0
    k = int(np.argmax(mag))
    if 0 < k < len(mag) - 1 and np.all(mag[k - 1:k + 2] > 0):
        a, b, c = np.log(mag[k - 1:k + 2])
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    else:
        shift = 0.0
    return float((k + shift) * (freqs[1] - freqs[0]))


def compare_signal(t: np.ndarray, ref: np.ndarray, test: np.ndarray, t_first: float, t_second: float,
                   t_free: float, zero: float = 0.0) -> dict:
    """Metrics of one signal (see the module docstring); frequencies from ``t_free`` on.

    ``zero``: the analytic signal below it is no response; every relative
    error is then ``None`` and ``at_rest`` says whether the prototype's is below it too.
    """
    dt = t[1] - t[0]
    window = (t >= t_first) & (t < t_second)
    if not window.any():
        window = np.ones(len(t), bool)  # no fault met: the whole run
    peak_ref = float(np.max(np.abs(ref[window])))
    peak_test = float(np.max(np.abs(test[window])))
    after = t >= t_free
    excited = float(np.max(np.abs(ref))) > zero
    f_ref = dominant_frequency(ref[after], dt) if excited else None
    f_test = dominant_frequency(test[after], dt) if excited else None
    return {
        "nrmse": nrmse(test, ref, zero),
        "peak_error": (peak_test - peak_ref) / peak_ref if peak_ref > zero else None,
        "peak_analytic": peak_ref,
        "peak_prototype": peak_test,
        "freq_analytic_hz": f_ref,
        "freq_prototype_hz": f_test,
        "freq_error": abs(f_test - f_ref) / f_ref if excited and f_ref > 0 else None,
        "excited": excited,
        "at_rest": bool(float(np.max(np.abs(test))) <= zero) if not excited else None,
    }


def impact_window(config: Config) -> tuple[float, float]:
    """First contact time and the time the second shoe pair reaches the fault (s)."""
    hoist, _, scenario = config
    return first_contact_time(hoist, scenario), second_pair_time(config)


def compare(config: Config, analytic=None, proto=None) -> tuple[dict, object, object]:
    """Run (or reuse) both models and compute the validation dict.

    Returns ``(report, analytic_result, prototype_result)``.
    """
    check_window(config)  # before the runs: a run that ends before the window opens has nothing to compare
    analytic = analytic_model.simulate(config) if analytic is None else analytic
    proto = prototype.simulate(config) if proto is None else proto
    t = analytic.t
    t_first, t_second = impact_window(config)
    report: dict = {}
    passed = True
    undefined = []
    for key, (name, unit) in SIGNALS.items():
        m = compare_signal(t, analytic[name], proto[name], t_first, t_second,
                           passage_time(config.hoist, config.scenario), ZERO[key])
        m["unit"] = unit
        if m["excited"]:
            m["pass"] = bool(all(m[k] is not None and abs(m[k]) <= lim for k, lim in TARGETS[key].items()))
        else:
            m["pass"] = m["at_rest"]
            undefined.append(f"{key} (prototype peak {m['peak_prototype']:.3g} {unit}, "
                             f"{'at rest' if m['at_rest'] else 'NOT at rest'})")
        passed &= m["pass"]
        report[key] = m
    ev = proto.meta["events"]
    report["contact_lost"] = ev["contact_lost"]
    report["contact_losses"] = ev["contact_losses"]
    report["rim_bounces"] = ev["brief_losses"]  # on the prototype, brief losses are rim bounces
    report["min_roller_force_n"] = ev["min_roller_force_n"]
    report["min_tyre_force_n"] = ev["min_tyre_force_n"]
    report["min_roller_force_analytic_n"] = float(analytic["roller_force"].min())
    report["differences"] = _differences(config, analytic, proto)
    report["mujoco_warnings"] = proto.meta["mujoco_warnings"]
    # What a user must hear about, per model (on the analytic model a contact
    # loss is the bilateral roller spring in tension, where a real roller lifts off).
    report["warnings"] = ([f"prototype: {w}" for w in run_warnings(proto.meta)]
                          + [f"analytic: {w}" for w in run_warnings(analytic.meta)])
    if undefined:
        report["warnings"].append(
            "no fault energy (no fault, or faults of zero size): the analytic response is zero, so NRMSE, peak "
            "error and frequencies are n/a; checked instead that the prototype stays at rest (below "
            f"{ZERO['displacement']:g} m, {ZERO['acceleration']:g} m/s^2): " + "; ".join(undefined))
    report["targets"] = TARGETS
    report["pass"] = bool(passed and proto.meta["ok"])
    report["impact_window_s"] = [t_first, t_second]
    report["config"] = config_to_dict(config)
    return report, analytic, proto


def _differences(config: Config, analytic, proto) -> dict:
    """Numbers for what the prototype has that the linear model lacks."""
    hoist = config.hoist
    lever = 0.5 * hoist.guide_span - hoist.roller_radius
    drag = float(np.max(np.abs(proto["drive_force"])))
    return {
        # Rim inertia at the envelope's slope break: contact force vs tyre force.
        "peak_contact_force_n": float(proto["roller_force"].max()),
        "peak_tyre_force_n": float(proto["tyre_force"].max()),
        "peak_roller_force_analytic_n": float(analytic["roller_force"].max()),
        # Vertical drag of the step edge, taken by the hoist drive; its moment
        # about the pitch axis at the roller's lateral lever arm.
        "peak_vertical_drag_n": drag,
        "peak_drag_pitch_moment_nm": drag * lever,
        # Exact pitch kinematics: second-order lateral error l * theta^2 / 2.
        "max_pitch_rad": float(np.max(np.abs(proto["theta"]))),
        "pitch_second_order_m": float(0.5 * max(hoist.l_h1, hoist.l_h2) * np.max(proto["theta"] ** 2)),
    }


def run_validation(config: Config, out_dir, keep_results: dict | None = None) -> dict:
    """Run both models, write ``validation.json`` into ``out_dir`` and return the validation dict.

    The overlays (the paper's Figs 6-7) are drawn from the report and the runs
    by :func:`hoist_mj.views.validation_figures.write_figures`.

    Parameters
    ----------
    config : hoist, fault and scenario (no damper force is applied).
    out_dir : directory for the outputs (created if missing).
    keep_results : a dict to receive the two runs (``analytic``, ``prototype``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report, analytic, proto = compare(config)
    if keep_results is not None:  # the caller wants the runs too (e.g. for a recording)
        keep_results.update(analytic=analytic, prototype=proto)
    write_json(out / "validation.json", report)
    return report

