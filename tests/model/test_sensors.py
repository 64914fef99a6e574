"""Tests of the sensor model (hoist_mj.model.sensors): identity when ideal, noise statistics, filter responses.

Statistical tolerances are five standard errors of the estimate (stated per
test), so a correct model fails about once in 3 million runs — and the runs
are seeded, so a pass is reproducible.  Filter responses are checked against
the exact discrete transfer function to 1e-9 (a least-squares fit of a
steady sinusoid, exact to round-off) and against the continuous one within
the discretisation error, a bound in ``ωT``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hoist_mj.model.sensors import (
    REALISTIC_ACC_BIAS,
    REALISTIC_ACC_NOISE,
    Measured,
    SensorParams,
    Sensors,
)

T = 1e-3
SIDE = np.array([1.0, -1.0, 1.0, -1.0])
ZERO = np.zeros(4)


def test_ideal_returns_the_inputs_bit_for_bit():
    sensors = Sensors(SensorParams(), T)
    assert sensors.ideal
    rng = np.random.default_rng(0)
    for _ in range(50):
        vals = (float(rng.normal()),) + tuple(rng.normal(size=4) for _ in range(4))
        out = sensors.observe(*vals)
        assert isinstance(out, Measured)
        assert out.acc == vals[0]
        for got, want in zip(out[1:], vals[1:]):
            np.testing.assert_array_equal(got, want)


def run_static(params, n, acc=0.0, v=ZERO, defl=ZERO):
    """n ticks of constant true values; readings stacked."""
    s = Sensors(params, T)
    out = [s.observe(acc, v, -SIDE * ZERO, defl, ZERO) for _ in range(n)]
    return (np.array([o.acc for o in out]), np.array([o.v for o in out]), np.array([o.vr for o in out]),
            np.array([o.deflection for o in out]), np.array([o.deflection_rate for o in out]))


@pytest.mark.slow
def test_accelerometer_noise_and_bias_statistics():
    # N = 100 000 samples: mean within 5 sigma/sqrt(N) of the bias, sample RMS
    # about the mean within 5/sqrt(2N) (relative) of sigma.
    sigma, bias, n = 0.02, 0.007, 100_000
    acc, _, _, _, _ = run_static(SensorParams(acc_noise=sigma, acc_bias=bias, seed=3), n, acc=0.25)
    err = acc - 0.25
    assert abs(err.mean() - bias) < 5 * sigma / math.sqrt(n)
    assert abs(err.std() / sigma - 1.0) < 5 / math.sqrt(2 * n)
    # White: lag-1 autocorrelation within 5/sqrt(N) of zero.
    e = err - err.mean()
    assert abs(np.dot(e[1:], e[:-1]) / np.dot(e, e)) < 5 / math.sqrt(n)


@pytest.mark.slow
def test_stroke_noise_statistics_true_velocities_pass_through():
    sigma, n = 2e-5, 100_000
    defl = np.array([0.001, -0.002, 0.003, 0.0])
    _, v, _, d, dr = run_static(SensorParams(stroke_noise=sigma, seed=4), n, defl=defl)
    err = d - defl
    assert np.all(np.abs(err.mean(axis=0)) < 5 * sigma / math.sqrt(n))
    assert np.all(np.abs(err.std(axis=0) / sigma - 1.0) < 5 / math.sqrt(2 * n))
    # Channels independent: correlation between two stroke sensors within 5/sqrt(N).
    assert abs(np.corrcoef(err[:, 0], err[:, 1])[0, 1]) < 5 / math.sqrt(n)
    # velocities = "true": the plant's own values, untouched.
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(dr, 0.0)


@pytest.mark.slow
def test_deterministic_by_seed_and_reset():
    p = SensorParams(acc_noise=0.02, stroke_noise=1e-5, seed=11, velocities="estimated")
    a, b = Sensors(p, T), Sensors(p, T)
    vals = [(0.1 * k, np.full(4, 0.001 * k), ZERO, np.full(4, 1e-4 * k), ZERO) for k in range(3000)]
    first = [a.observe(*x) for x in vals]
    second = [b.observe(*x) for x in vals]
    a.reset()
    third = [a.observe(*x) for x in vals]
    for f, s, t in zip(first, second, third):
        for i in range(5):
            np.testing.assert_array_equal(f[i], s[i])
            np.testing.assert_array_equal(f[i], t[i])
    other = Sensors(dataclasses.replace(p, seed=12), T).observe(*vals[0])
    assert other.acc != first[0].acc


def steady_response(filter_out, f_hz, n_periods_settle, n_periods_fit):
    """Complex gain of a linear filter from a sinusoid: fit out = A cos + B sin over whole periods."""
    omega = 2 * math.pi * f_hz
    per = 1.0 / f_hz
    n_settle = round(n_periods_settle * per / T)
    n_fit = round(n_periods_fit * per / T)
    k = np.arange(n_settle + n_fit)
    x = np.sin(omega * k * T)
    y = filter_out(x)[n_settle:]
    kk = k[n_settle:]
    basis = np.stack([np.sin(omega * kk * T), np.cos(omega * kk * T)], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(a, b)  # y = Re{(a + jb) e^{jωt}/j}: the gain applied to sin


def velocity_path(fc):
    def run(x):
        s = Sensors(SensorParams(velocities="estimated", highpass_hz=fc), T)
        return np.array([s.observe(0.0, np.full(4, xi), ZERO, ZERO, ZERO).v[0] for xi in x])
    return run


def rate_path(fl):
    def run(x):
        s = Sensors(SensorParams(velocities="estimated", rate_lowpass_hz=fl), T)
        out = [s.observe(0.0, ZERO, ZERO, np.full(4, xi), ZERO) for xi in x]
        # V_r is the stroke rate with the side signs applied: -s_i * rate_i.
        np.testing.assert_array_equal(out[-1].vr, -SIDE * out[-1].deflection_rate)
        return np.array([o.deflection_rate[0] for o in out])
    return run


@pytest.mark.parametrize("f_hz", [0.3, 1.0, 5.0, 40.0])
def test_leaky_integrator_frequency_response(f_hz):
    fc = 1.0  # a cut-off whose transient dies within the test (1/ω_c = 0.16 s)
    wc, w = 2 * math.pi * fc, 2 * math.pi * f_hz
    alpha, g = math.exp(-wc * T), (1 - math.exp(-wc * T)) / wc
    # Settle over >= 4 s (25 time constants: transient < 1e-10).
    settle = max(4, math.ceil(4 * f_hz))
    gain = steady_response(velocity_path(fc), f_hz, settle, 2)
    z = np.exp(1j * w * T)
    h_discrete = (g / T) * (1 - 1 / z) / (1 - alpha / z)
    assert abs(gain - h_discrete) < 1e-9
    # Continuous s/(s + ω_c): the discrete form adds a half-sample delay of
    # the period-mean acceleration and a gain (1 - α)/(ω_c T) = 1 - O(ω_c T):
    # |H_d/H_c - 1| <= ωT + ω_c T.
    h_cont = 1j * w / (1j * w + wc)
    assert abs(h_discrete / h_cont - 1) <= w * T + wc * T


@pytest.mark.parametrize("f_hz", [1.0, 15.0, 60.0])
def test_stroke_differentiator_frequency_response(f_hz):
    fl = 100.0
    wf, w = 2 * math.pi * fl, 2 * math.pi * f_hz
    beta = math.exp(-wf * T)
    gain = steady_response(rate_path(fl), f_hz, 2, 2)
    z = np.exp(1j * w * T)
    h_discrete = ((1 - beta) / T) * (1 - 1 / z) / (1 - beta / z)
    assert abs(gain - h_discrete) < 1e-9 * abs(h_discrete)
    # Continuous s ω_f/(s + ω_f); discretisation error within (ω + ω_f) T.
    h_cont = 1j * w * wf / (1j * w + wf)
    assert abs(h_discrete / h_cont - 1) <= (w + wf) * T


def test_bias_gives_the_leaky_integrators_closed_form_offset():
    # A constant bias b through dV/dt = b - ω_c V settles at b/ω_c (exactly, in the discrete form too).
    fc, bias = 2.0, 0.01
    _, v, _, _, _ = run_static(SensorParams(acc_bias=bias, velocities="estimated", highpass_hz=fc), 4000)
    wc = 2 * math.pi * fc
    np.testing.assert_allclose(v[-1], bias / wc, rtol=1e-9)
    # and the step response from rest: b/ω_c (1 - e^{-ω_c t}), t from the first integrated tick.
    t = (np.arange(4000) - 0) * T
    np.testing.assert_allclose(v[:, 0], bias / wc * (1 - np.exp(-wc * t)), rtol=1e-9, atol=1e-15)


def rms_standard_error(h, n):
    """Relative standard error of the sample RMS of n samples of white noise filtered by impulse response h.

    For a Gaussian process, var(sample variance) = (2 σ⁴ / n) Σ_k ρ_k² over all
    lags k, so the RMS has relative standard error sqrt(Σ ρ_k² / (2 n)).
    """
    h = np.asarray(h)
    gamma = np.correlate(h, h, mode="full")
    rho = gamma / gamma.max()
    return math.sqrt(np.sum(rho * rho) / (2 * n))


@pytest.mark.slow
def test_velocity_noise_variance_matches_the_filter():
    # White accelerometer noise sigma through V_k = α V_(k-1) + g a_k has
    # stationary variance g² σ² / (1 - α²); tolerance 5 standard errors of the
    # RMS of that correlated sequence.
    fc, sigma, n = 5.0, 0.05, 100_000
    _, v, _, _, _ = run_static(SensorParams(acc_noise=sigma, velocities="estimated", highpass_hz=fc, seed=5), n)
    wc = 2 * math.pi * fc
    alpha, g = math.exp(-wc * T), (1 - math.exp(-wc * T)) / wc
    expected = g * sigma / math.sqrt(1 - alpha * alpha)
    rms = v[1000:].std(axis=0)
    tol = 5 * rms_standard_error(g * alpha ** np.arange(2000), n - 1000)
    assert 0.03 < tol < 0.1  # ~32 ticks of correlation: 5 sqrt(32 / 2N) ~ 6 %
    assert np.all(np.abs(rms / expected - 1) < tol)


@pytest.mark.slow
def test_stroke_rate_noise_variance_matches_the_filter():
    # Stroke noise sigma differentiated and low-passed: the impulse response of
    # ((1-β)/T)(1 - z⁻¹)/(1 - β z⁻¹) is c, c(β-1), c(β-1)β, ... (c = (1-β)/T),
    # with squared sum c² · 2/(1+β).
    fl, sigma, n = 100.0, 1e-5, 100_000
    _, _, vr, _, dr = run_static(SensorParams(stroke_noise=sigma, velocities="estimated", rate_lowpass_hz=fl,
                                              seed=6), n)
    beta = math.exp(-2 * math.pi * fl * T)
    c = (1 - beta) / T
    expected = sigma * c * math.sqrt(2 / (1 + beta))
    h = np.concatenate([[c], c * (beta - 1) * beta ** np.arange(200)])
    assert math.sqrt(np.sum(h * h)) == pytest.approx(c * math.sqrt(2 / (1 + beta)), rel=1e-12)
    rms = dr[100:].std(axis=0)
    tol = 5 * rms_standard_error(h, n - 100)
    assert np.all(np.abs(rms / expected - 1) < tol)
    np.testing.assert_array_equal(vr, -SIDE * dr)


@pytest.mark.slow
def test_estimated_velocities_track_a_real_signal():
    # A 1 Hz container oscillation (its mode) read through the default 0.1 Hz
    # integrator: after the transient, V̂ - V is the filter's own error,
    # amplitude 0.05 |H_d - 1| (~0.1 of the signal, mostly phase lead); the 1e-3
    # margin covers the transient left after 25 time constants (e^-25 ~ 1e-11).
    p = SensorParams(velocities="estimated")
    s = Sensors(p, T)
    t = np.arange(60_000) * T
    v = 0.05 * np.sin(2 * math.pi * t)
    est = np.array([s.observe(0.0, np.full(4, vi), ZERO, ZERO, ZERO).v[0] for vi in v])
    late = slice(40_000, None)  # 40 s = 25 time constants of the 0.1 Hz leak
    wc, z = 2 * math.pi * 0.1, np.exp(1j * 2 * math.pi * T)
    alpha, g = math.exp(-wc * T), (1 - math.exp(-wc * T)) / wc
    h = (g / T) * (1 - 1 / z) / (1 - alpha / z)
    assert 0.09 < abs(h - 1) < 0.11
    assert np.max(np.abs(est[late] - v[late])) == pytest.approx(0.05 * abs(h - 1), rel=1e-3)


def test_realistic_preset():
    p = SensorParams.realistic(seed=2)
    assert not p.ideal and p.velocities == "estimated" and p.seed == 2
    assert p.acc_noise == REALISTIC_ACC_NOISE == pytest.approx(0.0222, rel=1e-3)  # 2.26 mg
    assert p.acc_bias == REALISTIC_ACC_BIAS == pytest.approx(0.00736, rel=1e-3)  # 0.75 mg


def test_metadata_like_the_other_parameter_sets():
    for f in dataclasses.fields(SensorParams):
        assert "unit" in f.metadata and f.metadata["doc"]


@pytest.mark.parametrize("kwargs, match", [
    ({"acc_noise": -0.1}, r"SensorParams\.acc_noise = -0\.1 m/s\^2 is invalid: allowed a finite number >= 0"),
    ({"acc_bias": float("inf")}, r"SensorParams\.acc_bias = inf m/s\^2 is invalid"),
    ({"stroke_noise": "x"}, r"SensorParams\.stroke_noise = 'x' m is invalid"),
    ({"highpass_hz": 0.0}, r"SensorParams\.highpass_hz = 0\.0 Hz is invalid: allowed a finite number > 0"),
    ({"seed": -1}, r"SensorParams\.seed = -1 is invalid: allowed an integer >= 0"),
    ({"seed": 1.5}, r"SensorParams\.seed = 1\.5 is invalid"),
    ({"velocities": "measured"}, r"SensorParams\.velocities = 'measured' is invalid: allowed one of"),
])
def test_bad_parameters_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SensorParams(**kwargs)


def test_rate_filter_above_nyquist_refused():
    with pytest.raises(ValueError, match=r"SensorParams\.rate_lowpass_hz = 600\.0 Hz is invalid: allowed a cut-off "
                                         r"at or below the Nyquist frequency 500 Hz"):
        Sensors(SensorParams(rate_lowpass_hz=600.0), T)
    with pytest.raises(ValueError, match=r"Sensors\.control_period = 0 s is invalid"):
        Sensors(SensorParams(), 0)
