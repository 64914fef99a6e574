"""The found faults re-simulated under the record's own motion and currents: the config, the run, the fit.

``faults_config`` turns a diagnosis into a config the project runs as it is
(``faults.toml``): the user's plant (with the tyre stiffness read from the
record), a hoisting cycle fitted to the record's motion, the faults that can
coexist on one guide.  ``resimulate`` runs it on the analytic model with the
record's currents played back (:mod:`hoist_mj.studies.diagnosis.replay`) and
the sensors ideal, and ``fit_report`` compares the run with the record, channel
by channel (NRMSE: the record model-checked against the trip).

The guide excitation of a long shaft through the project's own envelopes
(:mod:`hoist_mj.model.faults.profile`) samples the whole faulted stretch of a
guide as soon as one fault has no closed form (seconds for 500 m); here each
cluster of faults (faults closer than a roller diameter share one) is
evaluated only where a roller is on it, with the same envelope functions, and
the clusters added: the faces are the same, the run the same to the
envelopes' own accuracy (a test holds it to the project's excitation).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict, config_to_dict
from hoist_mj.model.damper_dynamics import DamperDynamicsParams
from hoist_mj.model.faults import guide_profile
from hoist_mj.model.guide import SHOE_SIDES, SIDE_SIGN, shoe_heights
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config
from hoist_mj.model.record import ACC_BOTTOM, ACC_TOP, STROKES, Record, nrmse, record_from_run
from hoist_mj.model.sensors import SensorParams
from hoist_mj.studies.diagnosis.channels import damper_currents

#: Seconds added to faults.toml's duration past the record's end, so the project's metrics window opens.
TAIL_S = 2.0


def record_heights(record: Record, config: Config) -> np.ndarray:
    """The centre of mass's height (m) at each sample (``position_m``, else the config's cycle)."""
    if record.position is not None:
        return np.asarray(record.position, dtype=float)
    return HoistCycle(config.scenario).height(record.time)


def fit_motion(t: np.ndarray, z: np.ndarray) -> tuple[dict, float]:
    """The constant-speed or trapezoid cycle (``[scenario]`` keys) nearest to heights ``z`` (m) at times ``t``
    (s, from 0), and its largest error (m)."""
    v = np.gradient(z, t)
    vmax = float(np.percentile(v, 99))
    const = {"profile": "constant", "speed": max(float((z[-1] - z[0]) / max(t[-1], 1e-9)), 1e-3),
             "start_height": float(z[0])}
    err_c = float(np.max(np.abs(z - (z[0] + const["speed"] * t))))
    best, err = const, err_c
    if v[0] < 0.5 * vmax and vmax > 0:
        rise = np.flatnonzero(v > 0.5 * vmax)
        a0 = 0.5 * vmax / max(t[rise[0]], 1e-3) if rise.size else 1.0
        x0 = [vmax, a0, a0, float(z[-1] - z[0])]

        def resid(x):
            cyc = HoistCycle(_trapezoid_scenario(x, z[0]))
            return cyc.height(t) - z

        try:
            sol = scipy.optimize.least_squares(resid, x0, bounds=([1e-3, 1e-3, 1e-3, 1e-3],
                                                                  [100.0, 50.0, 50.0, 1e5]), x_scale="jac")
            e = float(np.max(np.abs(sol.fun)))
            if e < err:
                s, a, d, L = (float(q) for q in sol.x)
                best, err = {"profile": "trapezoid", "speed": s, "acceleration": a, "deceleration": d,
                             "travel": L, "start_height": float(z[0])}, e
        except (ValueError, ParameterError):
            pass
    return best, err


def _trapezoid_scenario(x, z0):
    from hoist_mj.model.params import Scenario

    s, a, d, L = (float(q) for q in x)
    return Scenario(profile="trapezoid", speed=s, acceleration=a, deceleration=d, travel=L, start_height=float(z0),
                    faults=(), duration=1.0, control_period=0.001, physics_timestep=0.0005)


def scenario_table(record: Record, config: Config, extra_s: float = TAIL_S) -> tuple[dict, float]:
    """``[scenario]`` of the re-simulation: the record's rate, its motion fitted, ``extra_s`` past its end;
    and the motion fit's largest error (m)."""
    dt = record.dt
    t = record.time - record.time[0]
    z = record_heights(record, config)
    motion, err = fit_motion(t, z)
    n_ticks = int(round(t[-1] / dt)) + int(math.ceil(extra_s / dt))
    substeps = max(int(math.ceil(dt / config.scenario.physics_timestep - 1e-9)), 1)
    table = dict(config_to_dict(config)["scenario"])
    table.update(motion)
    table.update({"control_period": dt, "physics_timestep": dt / substeps, "duration": n_ticks * dt})
    return table, err


def faults_config(record: Record, config: Config, faults: list, k_r: float | None = None,
                  extra_s: float = TAIL_S) -> tuple[Config, list[dict], float]:
    """A config the project runs: ``config``'s plant (``k_r`` replaced when given), the record's motion, and
    as many of ``faults`` (``FoundFault``) as can coexist, most confident first.

    Returns ``(config, refused, motion error m)``: ``refused`` lists each fault left out and why (two faults
    overlapping on one guide, a fault below the upper rollers' start, ...).
    """
    base = config_to_dict(config)
    if k_r is not None:
        base["hoist"]["k_r"] = float(k_r)
    base["scenario"], err = scenario_table(record, config, extra_s)
    base["sensors"] = config_to_dict(config)["sensors"]
    kept, refused = [], []
    try:  # the usual case, checked once: every fault fits
        config_from_dict(dict(base, faults=[g.fault().as_table() for g in faults]))
        faults, kept = [], sorted(faults, key=lambda f: f.position)
    except ParameterError:
        pass
    for f in sorted(faults, key=lambda f: -f.confidence):
        trial = dict(base, faults=[g.fault().as_table() for g in kept + [f]])
        try:
            config_from_dict(trial)
        except ParameterError as exc:
            refused.append({"fault": f.as_dict(), "reason": str(exc)})
            continue
        kept.append(f)
    kept.sort(key=lambda f: f.position)
    base["faults"] = [g.fault().as_table() for g in kept]
    return config_from_dict(base), refused, err


def excitation(config: Config, t: np.ndarray) -> np.ndarray:
    """The guide excitation ``W = [x_r (4), xdot_r (4)]`` (m, m/s, lab x) at times ``t`` (s), as
    ``hoist_mj.model.guide.shoe_excitation`` gives it, cluster by cluster (see the module docstring)."""
    hoist, faults, sc = config
    cycle = HoistCycle(sc)
    z_cm = cycle.height(t)
    speed = np.full(t.shape, sc.speed) if cycle.constant else cycle.speed(t)
    W = np.zeros((len(t), 8))
    R = float(hoist.roller_radius)
    for i, (dz, side) in enumerate(zip(shoe_heights(hoist), SHOE_SIDES)):
        z = z_cm + dz
        y, slope = np.zeros(len(t)), np.zeros(len(t))
        for cluster in _clusters([(j, f) for j, f in enumerate(faults) if f.side == side], R):
            prof = guide_profile(side, tuple(cluster), R)
            lo = min(f.span()[0] for _, f in cluster) - 2.0 * R
            hi = max(f.span()[1] for _, f in cluster) + 2.0 * R
            inside = (z >= lo) & (z <= hi)
            if inside.any():
                yi, si = prof.envelope(z[inside])
                y[inside] += yi
                slope[inside] += si
            y[z > hi] += prof.final
        W[:, i] = SIDE_SIGN[side] * y
        W[:, 4 + i] = SIDE_SIGN[side] * slope * speed
    return W


def _clusters(faults: list, R: float) -> list[list]:
    """Faults of one guide grouped where their spans come within a roller diameter (they share an envelope)."""
    out: list[list] = []
    for j, f in sorted(faults, key=lambda jf: jf[1].span()[0]):
        if out and f.span()[0] - max(g.span()[1] for _, g in out[-1]) <= 2.0 * R + 1e-9:
            out[-1].append((j, f))
        else:
            out.append([(j, f)])
    return out


def resimulate(record: Record, config: Config, dampers: str = "none"):
    """Run ``config`` (from :func:`faults_config`) on the analytic model with the record's currents (through
    the lag of ``config``'s ``[damper]``) or the ``dampers`` assumption; ideal sensors.  Returns the run
    (``SimResult``) and its record (the record's samples only)."""
    from hoist_mj.sim import loop
    from hoist_mj.sim.analytic import AnalyticPlant

    sc = config.scenario
    quiet = config._replace(scenario=_replace(sc, sensors=SensorParams(), damper=DamperDynamicsParams()))
    bare = quiet._replace(faults=(), scenario=_replace(quiet.scenario, faults=()))
    plant = AnalyticPlant(bare)
    t_all = np.arange(sc.n_ticks + 2) * sc.control_period
    plant._W_all = excitation(quiet, t_all)
    plant.reset()
    controller = _controller(record, config, dampers, sc.n_ticks + 1)
    result = loop.run(bare, controller, plant=plant)
    n = record.n
    rec = record_from_run(result, quiet, source="re-simulation")
    return result, rec.slice(0, n)


def _replace(obj, **kw):
    import dataclasses

    return dataclasses.replace(obj, **kw)


def _controller(record: Record, config: Config, dampers: str, n: int):
    from controllers import make
    from hoist_mj.studies.diagnosis.replay import Replay

    cur = damper_currents(record, config.scenario.damper, dampers)
    if cur is None:
        return make("none")
    # Past the record's end the last currents are held.
    full = np.vstack([cur, np.repeat(cur[-1:], max(n - len(cur), 0), axis=0)])[:n]
    return Replay(full, config.scenario.control_period)


def fit_report(record: Record, model: Record) -> dict:
    """NRMSE (-) of each channel of the re-simulation against the record, means removed (an accelerometer's
    bias is not the model's business); and the channels' RMS (SI)."""
    out = {}
    pairs = [(ACC_TOP, record.acc_top, model.acc_top), (ACC_BOTTOM, record.acc_bottom, model.acc_bottom)]
    if record.strokes is not None:
        pairs += [(c, record.strokes[:, i], model.strokes[:, i]) for i, c in enumerate(STROKES)]
    for name, meas, sim in pairs:
        m = meas - np.mean(meas)
        s = sim - np.mean(sim)
        out[name] = {"nrmse": nrmse(m, s), "rms_record": float(np.sqrt(np.mean(m * m))),
                     "rms_model": float(np.sqrt(np.mean(s * s)))}
    return out
