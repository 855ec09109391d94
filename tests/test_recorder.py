"""The logger: anti-alias filter against the Butterworth's closed form and scipy's group
delay, sampling, bias and quantisation, and the refusals."""

import math

import numpy as np
import pytest
import scipy.signal

from roadest import iso8608, logger_model, vehicle

DT = 1e-3


def _fit(y, t, f):
    """Amplitude and phase (rad) of the least-squares sinusoid of frequency f."""
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    (s, c), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return math.hypot(s, c), math.atan2(c, s)


def _butterworth_power(f, fc, order):
    """|H|^2 of the bilinear-transform Butterworth low-pass at fc on the DT grid."""
    w = np.tan(np.pi * np.asarray(f) * DT) / np.tan(np.pi * fc * DT)
    return 1.0 / (1.0 + w ** (2 * order))


def _tau0(fc, order):
    """Group delay at 0 Hz of that filter: sum over the Butterworth poles of -Re(p) / |p|^2,
    i.e. 1 / (2 pi fc' sin(pi / 2N)) at the warped cut-off fc'."""
    fcw = math.tan(math.pi * fc * DT) / (math.pi * DT)
    return 1.0 / (2 * math.pi * fcw * math.sin(math.pi / (2 * order)))


@pytest.mark.parametrize("rate", [100.0, 128.0])  # exact decimation by 10; a cubic spline
@pytest.mark.parametrize("order", [2, 4, 8])
def test_zero_phase_gain_on_sinusoids(rate, order):
    n = 12001
    t = np.arange(n) * DT
    fc = 0.4 * rate
    tl = logger_model.logger_times(n, DT, rate)
    for f in (2.0, 10.0, 25.0, fc, 1.2 * fc):
        rec, dt_log = logger_model.record(
            {"a1": np.sin(2 * np.pi * f * t)}, DT, rate_hz=rate, antialias_order=order
        )
        assert dt_log == 1.0 / rate and rec["a1"].shape == tl.shape
        gain = _butterworth_power(f, fc, order)
        # no delay, gain |H|^2; the spline's error is ~(2 pi f dt)^4 / 400 (4e-8 at 10 Hz,
        # 1.5e-6 at 25 Hz), exact decimation's is rounding (5e-13).
        tol = 1e-11 + (0.0 if rate == 100.0 else (2 * np.pi * f * DT) ** 4 / 100)
        inner = (tl > 1.0) & (tl < tl[-1] - 1.0)
        err = rec["a1"][inner] - gain * np.sin(2 * np.pi * f * tl[inner])
        assert np.max(np.abs(err)) < tol, f
    np.testing.assert_allclose(
        logger_model.antialias_response([0.0, 10.0, fc], DT, rate, order=order).real,
        _butterworth_power([0.0, 10.0, fc], fc, order),
        rtol=1e-12,
    )
    assert _butterworth_power(fc, fc, order) == pytest.approx(0.5)  # -6 dB at fc


@pytest.mark.parametrize("order", [1, 4, 8])
def test_causal_gain_and_delay(order):
    n, rate = 12001, 100.0
    fc = 0.4 * rate
    t = np.arange(n) * DT
    tl = logger_model.logger_times(n, DT, rate)
    steady = tl > 2.0
    sos = logger_model.antialias_sos(DT, rate, order=order)
    for f in (0.5, 5.0, 20.0, fc, 1.2 * fc):
        rec, _ = logger_model.record(
            {"a2": np.cos(2 * np.pi * f * t)},
            DT,
            rate_hz=rate,
            phase="causal",
            antialias_order=order,
        )
        amp, phase = _fit(rec["a2"][steady], tl[steady], f)
        assert amp == pytest.approx(math.sqrt(_butterworth_power(f, fc, order)), rel=1e-9), f
        h = logger_model.antialias_response(f, DT, rate, order=order, phase="causal")
        # cos(wt + arg H) = sin(wt + arg H + pi/2)
        assert np.angle(np.exp(1j * (phase - np.pi / 2 - np.angle(h)))) == pytest.approx(
            0, abs=1e-9
        )
    # A ramp comes out delayed by the group delay at 0 Hz (closed form), which scipy's
    # group_delay confirms; the recording lags the road by ~10 ms at N = 4.
    tau0 = _tau0(fc, order)
    b, a = scipy.signal.sos2tf(sos)
    _, gd = scipy.signal.group_delay((b, a), w=[2 * np.pi * 0.1 * DT])
    assert gd[0] * DT == pytest.approx(tau0, rel=1e-5)
    rec, _ = logger_model.record(
        {"deflection": 0.3 + 2.0 * t}, DT, rate_hz=rate, phase="causal", antialias_order=order
    )
    np.testing.assert_allclose(
        rec["deflection"][steady], 0.3 + 2.0 * (tl[steady] - tau0), rtol=0, atol=1e-11
    )
    # the zero-phase filter keeps the ramp where it is, up to the ends
    zero, _ = logger_model.record(
        {"deflection": 0.3 + 2.0 * t}, DT, rate_hz=rate, antialias_order=order
    )
    np.testing.assert_allclose(zero["deflection"], 0.3 + 2.0 * tl, rtol=0, atol=1e-10)


def test_sample_times_and_values_of_a_ramp():
    n = 2001  # 0 .. 2 s
    t = np.arange(n) * DT
    ramp = -0.1 + 0.7 * t
    np.testing.assert_array_equal(logger_model.logger_times(n, DT, 100.0), np.arange(201) / 100.0)
    tl = logger_model.logger_times(n, DT, 128.0)  # 1 / (rate dt) = 7.8125: spline
    np.testing.assert_array_equal(tl, np.arange(257) / 128.0)
    assert logger_model.logger_times(n, DT, 1000.0).size == n
    assert logger_model.logger_times(n, DT, 30.0)[-1] == pytest.approx(60 / 30.0)  # 2 s exactly
    np.testing.assert_array_equal(logger_model.resample(ramp, DT, 100.0), ramp[::10])
    np.testing.assert_allclose(logger_model.resample(ramp, DT, 128.0), -0.1 + 0.7 * tl, atol=1e-14)
    for rate, times in ((100.0, np.arange(201) / 100.0), (128.0, tl)):
        rec, dt_log = logger_model.record({"a1": ramp, "a2": 2 * ramp}, DT, rate_hz=rate)
        assert dt_log == 1 / rate
        np.testing.assert_allclose(rec["a1"], -0.1 + 0.7 * times, atol=1e-10)
        np.testing.assert_allclose(rec["a2"], 2 * (-0.1 + 0.7 * times), atol=1e-10)
    # (samples, n) signals: rows are independent
    rows = np.stack([ramp, np.sin(2 * np.pi * 3 * t)])
    both, _ = logger_model.record({"a1": rows}, DT, rate_hz=128.0, phase="causal")
    one, _ = logger_model.record({"a1": rows[1]}, DT, rate_hz=128.0, phase="causal")
    np.testing.assert_allclose(both["a1"][1], one["a1"], rtol=0, atol=1e-14)


def test_true_road_on_the_logger_grid():
    prof = iso8608.taper(iso8608.profile("C", 60.0, 0.05, np.random.default_rng(3)), 0.05, 5.0)
    road = vehicle.road_to_time(prof, 0.05, 15.0, DT)
    n = road.size
    for rate in (50.0, 100.0, 128.0):
        truth = vehicle.road_to_time(prof, 0.05, 15.0, 1 / rate, duration=(n - 1) * DT)
        ours = logger_model.resample(road, DT, rate)
        assert truth.shape == ours.shape == logger_model.logger_times(n, DT, rate).shape
        tol = 1e-13 if rate != 128.0 else 6e-3  # measured 3e-14; 1.9e-3 for the spline
        assert np.max(np.abs(truth - ours)) < tol * np.std(truth)


def test_quantisation():
    rng = np.random.default_rng(7)
    x = 0.37 * rng.standard_normal((3, 20000))
    q = 0.01
    rec, dt_log = logger_model.record({"a1": x}, DT, quantum={"a1": q})
    assert dt_log == DT
    steps = rec["a1"] / q
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)  # multiples of the step
    err = rec["a1"] - x
    assert np.max(np.abs(err)) <= 0.5 * q * (1 + 1e-9)
    assert abs(np.mean(err)) < 4 * q / math.sqrt(12 * err.size)  # unbiased
    assert np.std(err) == pytest.approx(q / math.sqrt(12), rel=0.02)  # uniform error
    # nearest multiple, ties to even
    small, _ = logger_model.record(
        {"deflection": np.array([0.26, 0.24, -0.26, 0.75])}, DT, quantum={"deflection": 0.5}
    )
    np.testing.assert_array_equal(small["deflection"], [0.5, 0.0, -0.5, 1.0])


def test_bias_is_exact_and_per_sensor():
    rng = np.random.default_rng(8)
    x = {"a1": rng.standard_normal(3000), "a2": rng.standard_normal(3000)}
    rec, _ = logger_model.record(x, DT, bias={"a1": 0.05})
    np.testing.assert_array_equal(rec["a1"], x["a1"] + 0.05)
    np.testing.assert_array_equal(rec["a2"], x["a2"])
    plain, _ = logger_model.record(x, DT, rate_hz=100.0, phase="causal")
    biased, _ = logger_model.record(x, DT, rate_hz=100.0, phase="causal", bias={"a2": -0.2})
    np.testing.assert_allclose(biased["a2"] - plain["a2"], -0.2, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(biased["a1"], plain["a1"])
    # bias then quantisation: the offset is recorded to the step
    both, _ = logger_model.record(x, DT, bias={"a1": 0.05}, quantum={"a1": 0.1})
    np.testing.assert_allclose(both["a1"], 0.1 * np.round((x["a1"] + 0.05) / 0.1), atol=1e-15)
    # the ideal recorder (defaults) changes nothing
    same, dt_log = logger_model.record(x, DT)
    assert dt_log == DT and all(np.array_equal(same[k], x[k]) for k in x)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rate_hz": 0.0}, "rate_hz must be a finite number > 0"),
        ({"rate_hz": -100.0}, "rate_hz"),
        ({"rate_hz": np.nan}, "rate_hz"),
        ({"rate_hz": 2000.0}, r"rate_hz must be in \(0, 1000\] Hz"),
        ({"rate_hz": 100.0, "antialias_cutoff": 0.0}, "antialias_cutoff"),
        ({"rate_hz": 100.0, "antialias_cutoff": 0.6}, r"antialias_cutoff must be in \(0, 0.5\]"),
        ({"rate_hz": 1000.0, "antialias_cutoff": 0.5}, "Nyquist"),
        ({"rate_hz": 100.0, "antialias_order": 0}, "antialias_order must be in 1..10"),
        ({"rate_hz": 100.0, "antialias_order": 11}, "antialias_order"),
        ({"rate_hz": 100.0, "antialias_order": 2.5}, "antialias_order must be an integer"),
        ({"rate_hz": 100.0, "antialias_order": True}, "antialias_order"),
        ({"phase": "linear"}, "phase must be one of zero, causal"),
        ({"bias": {"x1": 0.1}}, "bias keys must be among a1, a2, deflection"),
        ({"bias": {"a2": 0.1}}, "signals has no 'a2'"),
        ({"bias": {"a1": np.inf}}, r"bias\['a1'\] must be a finite number \(m/s\^2\)"),
        ({"bias": {"a1": "big"}}, "bias"),
        ({"quantum": {"a1": 0.0}}, r"quantum\['a1'\] must be a finite number > 0"),
        ({"quantum": {"a1": -0.01}}, "quantum"),
        ({"quantum": [0.01]}, "quantum must be a mapping"),
    ],
)
def test_bad_inputs_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        logger_model.record({"a1": np.zeros(500)}, DT, **kwargs)


def test_bad_signals_are_refused():
    with pytest.raises(ValueError, match="non-empty mapping"):
        logger_model.record({}, DT, rate_hz=100.0)
    with pytest.raises(ValueError, match="same shape"):
        logger_model.record({"a1": np.zeros(500), "a2": np.zeros(400)}, DT)
    with pytest.raises(ValueError, match=r"signals\['a1'\] contains 1 NaN"):
        logger_model.record({"a1": np.array([0.0, np.nan, 0.0])}, DT)
    with pytest.raises(ValueError, match="dt"):
        logger_model.record({"a1": np.zeros(500)}, 0.0)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        logger_model.logger_times(0, DT, 100.0)
