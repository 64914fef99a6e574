"""From a record to what each shoe level saw of the guides: the narrowing and the centreline, in time.

The physics (docs/diagnosis.md §1 derives it; ``tests/studies/test_diagnosis_physics.py``
checks it on the prototype).  At one shoe level the container sits between
two shoes, one on each guide.  In each shoe's own coordinate (``+`` into its
guide's rollers, i.e. towards the container), with ``rho`` the roller-centre
path of its guide face (the face offset into the rollers, through the roller's
envelope), ``xi`` the shoe's position, ``delta`` its buffer deflection and
``F = k_s delta + c_s delta' + f_damper`` the buffer force, the shoe's own
equation of motion is

    k_r (rho - xi) + c_r (rho' - xi') = m_r xi'' + F

so the tyre compression ``tau = rho - xi`` is ``(m_r xi'' + F) / k_r`` through
the tyre's own lag ``c_r / k_r`` (1.4 ms on the default plant).  With ``a`` the
container's lateral position at the level (lab ``x``), ``xi_A = a + delta_A``
and ``xi_B = -a + delta_B``, so:

* the **narrowing** ``n = rho_A + rho_B = delta_A + delta_B + tau_A + tau_B``
  needs the strokes and no container motion at all (``a`` cancels, and so
  does the container's acceleration in ``xi_A'' + xi_B''``): it is the gap
  between the two faces, seen by the buffers;
* the **centreline** ``c = (rho_A - rho_B) / 2 = a + (delta_A - delta_B)/2 +
  (tau_A - tau_B)/2`` (the common shift of the two faces, lab ``x``) needs the
  container's motion ``a``, from the accelerometer at that level integrated
  twice.  Without strokes, the net buffer force of the level ``P = F_A - F_B``
  follows from the two accelerometers and the container's mass and inertia
  (``m x_c'' = P_bottom + P_top``, ``J theta'' = l_h2 P_top - l_h1 P_bottom``),
  and ``c = a + e + tau_c`` with ``e = (delta_A - delta_B)/2`` from
  ``2 k_s e + 2 c_s e' + (f_A - f_B) = P`` and ``tau_c`` the mean tyre
  compression ``(m_r (a + e)'' + P/2) / k_r``.

A face on guide A pushed into its rollers by ``y`` adds ``y`` to ``n`` and
``y/2`` to ``c``; on guide B it adds ``y`` to ``n`` and ``-y/2`` to ``c``.  The
container moves with ``c`` only: without strokes a bump on A and a dip on B
are the same record.

Every channel is smoothed by one Gaussian of ``SMOOTH_S`` in time (its
derivatives give the rates), so a channel is the true path through that
Gaussian plus noise: templates compared with a channel are smoothed alike.
The term that carries the tyre stiffness, and the one that carries the mass,
are kept apart (``n = X + r Y``; ``c = A + r B`` or ``A + mu B``) so the
diagnosis can read the plant's true ``k_r`` (or ``m``) from the record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.ndimage
import scipy.signal

from hoist_mj.errors import ParameterError
from hoist_mj.model import mr_damper
from hoist_mj.model.damper_dynamics import DamperDynamicsParams, DamperLag
from hoist_mj.model.params import HoistParams
from hoist_mj.model.record import Record

#: The two shoe levels and their shoes (0-based): lower pair 1, 2; upper pair 3, 4.
LEVELS = ("bottom", "top")
LEVEL_SHOES = {"bottom": (0, 1), "top": (2, 3)}
#: Standard deviation (s) of the Gaussian every channel is smoothed by: -3 dB near 47 Hz, short
#: against a fault (4 cm at 10 m/s), long enough to tame the twice-differentiated stroke noise.
SMOOTH_S = 0.004
#: How the dampers act when a record has no current columns (``Channels.dampers``).
DAMPER_ASSUMPTIONS = {"none": None, "passive_off": 0.0, "passive_on": 1.0}


def slow_part(x: np.ndarray, sigma: float) -> np.ndarray:
    """A Gaussian-like smoothing of ``x`` over ``sigma`` samples at linear cost: three passes of a running mean
    (their variance is the Gaussian's), for taking out long waves."""
    width = max(int(round(math.sqrt(4.0 * sigma * sigma + 1.0))), 1)
    out = np.asarray(x, dtype=float)
    for _ in range(3):
        out = scipy.ndimage.uniform_filter1d(out, width, mode="nearest")
    return out


def smooth(x: np.ndarray, sigma: float, order: int = 0, dt: float = 1.0) -> np.ndarray:
    """Gaussian smoothing of ``x`` along axis 0 (``sigma`` in samples), or its ``order``-th derivative per ``dt``."""
    out = scipy.ndimage.gaussian_filter1d(np.asarray(x, dtype=float), sigma, axis=0, order=order, mode="nearest",
                                          truncate=5.0)
    return out / dt**order if order else out


def first_order_lag(x: np.ndarray, time_constant: float, dt: float) -> np.ndarray:
    """``y`` with ``time_constant y' + y = x`` (causal, exact for ``x`` linear between samples)."""
    if time_constant <= 0:
        return np.asarray(x, dtype=float).copy()
    a = np.exp(-dt / time_constant)
    # First-order hold: y_k = a y_(k-1) + b0 x_k + b1 x_(k-1), exact for piecewise-linear x.
    q = time_constant / dt
    b0 = 1.0 - q * (1.0 - a)
    b1 = q * (1.0 - a) - a
    zi = scipy.signal.lfiltic([b0, b1], [1.0, -a], y=[x[0]], x=[x[0]]) if np.ndim(x) == 1 else None
    if zi is not None:
        return scipy.signal.lfilter([b0, b1], [1.0, -a], x, zi=zi)[0]
    return np.column_stack([first_order_lag(x[:, j], time_constant, dt) for j in range(x.shape[1])])


def effective_currents(commands: np.ndarray, lag: DamperDynamicsParams, dt: float) -> np.ndarray:
    """The currents (A) the dampers acted on, per sample: the commands through the config's lag
    (:class:`hoist_mj.model.damper_dynamics.DamperLag`, tick by tick; the same recurrence as one linear
    filter when the lag is the same up and down)."""
    damper = DamperLag(lag, dt)
    cmd = np.asarray(commands, dtype=float)
    if damper.ideal:
        return cmd
    if lag.time_constant_up == lag.time_constant_down:
        # state_(k+1) = a state_k + (1 - a) c_k; applied_k = c_k + b (state_k - c_k), from state_0 = 0.
        a, b = damper._up
        state = np.zeros_like(cmd)
        state[1:] = scipy.signal.lfilter([0.0, 1.0 - a], [1.0, -a], cmd, axis=0)[1:]
        return cmd + b * (state - cmd)
    return np.array([damper.step(c) for c in cmd])


def damper_currents(rec: Record, lag: DamperDynamicsParams, assumption: str) -> np.ndarray | None:
    """The dampers' effective currents (A, ``(n, 4)``): the record's commands through the lag, or (no current
    columns) the ``assumption`` (a key of :data:`DAMPER_ASSUMPTIONS`); None when no damper is fitted."""
    if rec.currents is not None:
        cur = effective_currents(rec.currents, lag, rec.dt)
    else:
        if assumption not in DAMPER_ASSUMPTIONS:
            raise ParameterError(f"--dampers {assumption!r} is invalid: allowed one of "
                                 f"{', '.join(DAMPER_ASSUMPTIONS)}")
        level = DAMPER_ASSUMPTIONS[assumption]
        if level is None:
            return None
        cur = effective_currents(np.full((rec.n, 4), level), lag, rec.dt)
    return np.clip(cur, mr_damper.I_MIN, mr_damper.I_MAX)


def damper_forces(rec: Record, strokes: np.ndarray, rates: np.ndarray, lag: DamperDynamicsParams,
                  assumption: str, sigma: float = 0.0) -> np.ndarray:
    """Damper forces (N, ``(n, 4)``) at the given strokes and rates (:func:`damper_currents`; zero with no
    damper fitted).  ``sigma`` (samples): the currents are smoothed alike, so that with smoothed strokes the
    result stands for the smoothed force (the force is affine in the current on its lower branch: a law
    that switches every tick, as on-off skyhook does, would otherwise leave its switching in the channels)."""
    currents = damper_currents(rec, lag, assumption)
    if currents is None:
        return np.zeros_like(strokes)
    if sigma > 0:
        currents = np.clip(smooth(currents, sigma), mr_damper.I_MIN, mr_damper.I_MAX)
    return mr_damper.force(strokes, rates, currents)


@dataclass
class Channels:
    """Each level's view of the guides along the trip (SI; arrays of the record's length).

    ``z[level]`` is the height (m) of that level's roller centres.  The narrowing is
    ``narrowing_base + r * narrowing_tyre`` and the centreline ``centreline_base + r * centreline_scaled``
    where ``r`` scales what the assumed plant contributes: ``k_r(assumed) / k_r(true)`` with strokes,
    ``m(true) / m(assumed)`` without (see the module docstring).
    """

    t: np.ndarray
    dt: float
    z_cm: np.ndarray
    speed: np.ndarray
    z: dict[str, np.ndarray]
    has_strokes: bool
    sigma: float
    narrowing_base: dict[str, np.ndarray] = field(default_factory=dict)
    narrowing_tyre: dict[str, np.ndarray] = field(default_factory=dict)
    centreline_base: dict[str, np.ndarray] = field(default_factory=dict)
    centreline_scaled: dict[str, np.ndarray] = field(default_factory=dict)
    #: The smoothed, bias-free accelerations at each level (m/s^2), for the gap detector and figures.
    acc: dict[str, np.ndarray] = field(default_factory=dict)
    acc_bias: dict[str, float] = field(default_factory=dict)

    def narrowing(self, level: str, r: float = 1.0) -> np.ndarray:
        return self.narrowing_base[level] + r * self.narrowing_tyre[level]

    def centreline(self, level: str, r: float = 1.0) -> np.ndarray:
        return self.centreline_base[level] + r * self.centreline_scaled[level]


def _integrate_twice(acc: np.ndarray, dt: float) -> np.ndarray:
    """Position (m) from an acceleration sampled as period means (m/s^2): velocity by running sum (exact for
    period means), position by the trapezoid rule; starts at rest."""
    v = np.cumsum(acc) * dt
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    return x


def build_channels(rec: Record, hoist: HoistParams, lag: DamperDynamicsParams, positions: np.ndarray,
                   dampers: str = "none", use_strokes: bool = True) -> Channels:
    """The channels of ``rec`` on the plant ``hoist`` (see :class:`Channels` and the module docstring).

    ``positions``: the centre of mass's height (m) at each sample (the record's ``position_m`` or the
    config's cycle).  ``use_strokes=False`` builds the accelerations-only channels even when the
    record has strokes.
    """
    dt = rec.dt
    sig = max(SMOOTH_S / dt, 1.0)
    speed = np.gradient(positions, dt)
    z = {"bottom": positions - hoist.l_h1, "top": positions + hoist.l_h2}
    ch = Channels(t=rec.time, dt=dt, z_cm=positions, speed=speed, z=z,
                  has_strokes=use_strokes and rec.has_strokes, sigma=sig)
    raw = {"bottom": rec.acc_bottom, "top": rec.acc_top}
    for level, a in raw.items():
        # The accelerometer's bias: over a trip the container starts and ends at rest laterally, so the mean
        # acceleration is the bias (to the final lateral velocity over the duration).
        ch.acc_bias[level] = float(np.mean(a))
        ch.acc[level] = smooth(a - ch.acc_bias[level], sig)
    disp = {level: smooth(_integrate_twice(raw[level] - ch.acc_bias[level], dt), sig) for level in LEVELS}
    k_r, c_r, m_r = hoist.k_r, hoist.c_r, hoist.m_r
    if ch.has_strokes:
        d = smooth(rec.strokes, sig)
        dd = smooth(rec.strokes, sig, 1, dt)
        ddd = smooth(rec.strokes, sig, 2, dt)
        F = hoist.k_s * d + hoist.c_s * dd + damper_forces(rec, d, dd, lag, dampers, sig)
        for level, (ia, ib) in LEVEL_SHOES.items():
            acc = ch.acc[level]
            # m_r xi'' + F per shoe, over k_r, through the tyre's lag: the tyre compressions (assumed k_r).
            ta = first_order_lag((m_r * (acc + ddd[:, ia]) + F[:, ia]) / k_r, c_r / k_r, dt)
            tb = first_order_lag((m_r * (-acc + ddd[:, ib]) + F[:, ib]) / k_r, c_r / k_r, dt)
            ch.narrowing_base[level] = d[:, ia] + d[:, ib]
            ch.narrowing_tyre[level] = ta + tb
            ch.centreline_base[level] = disp[level] + 0.5 * (d[:, ia] - d[:, ib])
            ch.centreline_scaled[level] = 0.5 * (ta - tb)
        return ch
    # Accelerations only: the net buffer force of each level from the container's two equations.
    span = hoist.l_h1 + hoist.l_h2
    a_top, a_bot = ch.acc["top"], ch.acc["bottom"]
    a_c = (hoist.l_h1 * a_top + hoist.l_h2 * a_bot) / span
    theta_dd = (a_top - a_bot) / span
    p_top = (hoist.J * theta_dd + hoist.l_h1 * hoist.m * a_c) / span
    forces = {"top": p_top, "bottom": hoist.m * a_c - p_top}
    for level, (ia, ib) in LEVEL_SHOES.items():
        P = forces[level]
        e = _buffer_common_mode(P, rec, hoist, lag, dampers, ia, ib, dt)
        e_dd = np.gradient(np.gradient(e, dt), dt)
        tau = first_order_lag((m_r * (ch.acc[level] + e_dd) + 0.5 * P) / k_r, c_r / k_r, dt)
        ch.centreline_base[level] = disp[level]
        ch.centreline_scaled[level] = e + tau
    return ch


def _buffer_common_mode(P: np.ndarray, rec: Record, hoist: HoistParams, lag: DamperDynamicsParams, dampers: str,
                        ia: int, ib: int, dt: float) -> np.ndarray:
    """``e = (delta_A - delta_B)/2`` of one level from its net buffer force ``P`` (N): solves
    ``2 k_s e + 2 c_s e' + f_A - f_B = P`` with the dampers' forces at ``delta_A = e``, ``delta_B = -e``
    (the narrowing, which accelerations cannot see, taken as zero)."""
    k_s, c_s = hoist.k_s, hoist.c_s
    cur = damper_currents(rec, lag, dampers)
    if cur is None:
        return first_order_lag(P / (2.0 * k_s), c_s / k_s, dt)
    n = len(P)
    ia_cur, ib_cur = np.clip(cur[:, ia], 0, 1).tolist(), np.clip(cur[:, ib], 0, 1).tolist()
    f = mr_damper.force_scalar
    e = np.zeros(n)
    prev = 0.0
    Pl = P.tolist()
    for k in range(1, n):
        # Implicit Euler in e' (the damper force is increasing in the stroke rate: one root), by secant steps.
        target = Pl[k]
        ia_k, ib_k = ia_cur[k], ib_cur[k]

        def g(rate, prev=prev, target=target, ia_k=ia_k, ib_k=ib_k):
            x = prev + rate * dt
            return 2 * k_s * x + 2 * c_s * rate + f(x, rate, ia_k) - f(-x, -rate, ib_k) - target

        r0 = (target - 2 * k_s * prev) / (2 * c_s)
        r1 = r0 * 0.9 - 1e-4
        g0, g1 = g(r0), g(r1)
        for _ in range(8):
            if g1 == g0:
                break
            r0, r1 = r1, r1 - g1 * (r1 - r0) / (g1 - g0)
            g0, g1 = g1, g(r1)
            if abs(g1) < 1e-3:
                break
        prev = prev + r1 * dt
        e[k] = prev
    return e
