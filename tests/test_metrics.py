"""roadest.metrics against closed forms: scalings, band limits, windows, signs."""

import numpy as np
import pytest
import scipy.signal

from roadest import iso8608, metrics, vehicle

DT = 1e-3
SPEED = 15.0


@pytest.fixture(scope="module")
def roads():
    rng = np.random.default_rng(8)
    prof = iso8608.profile("C", 140.0, 0.05, rng, n_profiles=4)
    from roadest import vehicle

    return vehicle.road_to_time(prof, 0.05, SPEED, DT)


def _sine(n_cyc, n_t, amp=1.0, phase=0.0):
    x = SPEED * DT * np.arange(n_t)
    return amp * np.sin(2 * np.pi * n_cyc * x + phase)


def test_identity_zero_and_scaling(roads):
    true = roads
    np.testing.assert_allclose(metrics.relative_error(true, true, DT, SPEED), 0.0, atol=1e-9)
    np.testing.assert_allclose(
        metrics.relative_error(true, np.zeros_like(true), DT, SPEED), 100.0, rtol=1e-9
    )
    np.testing.assert_allclose(metrics.relative_error(true, 1.3 * true, DT, SPEED), 30.0, rtol=1e-9)
    np.testing.assert_allclose(metrics.rms_error(true, 0.5 * true, DT, SPEED), 50.0, rtol=1e-9)
    # Gd scales with the square of the amplitude: 2x the road is +300 %.
    np.testing.assert_allclose(metrics.gd_error(true, 2.0 * true, DT, SPEED), 300.0, rtol=1e-9)
    np.testing.assert_allclose(
        metrics.correlation(true, 3.0 * true + 0.2, DT, SPEED), 1.0, atol=1e-12
    )
    np.testing.assert_allclose(metrics.correlation(true, -true, DT, SPEED), -1.0, atol=1e-12)


def test_out_of_band_errors_are_ignored(roads):
    true = roads
    n = true.shape[-1]
    # 3 cycles/m (wavelength 0.33 m, 5 mm: about the road's in-band rms), an offset and a
    # 0.005 cycles/m swell of 5 cm: all outside 0.05..1 cycles/m.
    junk = _sine(3.0, n, 0.005) + 0.02 + _sine(0.005, n, 0.05)
    assert np.all(metrics.relative_error(true, true + junk, DT, SPEED) < 1.0)
    # The same 5 mm inside the band is counted: about 5 mm / sqrt(2) against the road's rms.
    in_band = metrics.relative_error(true, true + _sine(0.3, n, 0.005), DT, SPEED)
    w = metrics.central_window(n, DT, SPEED, metrics.DEFAULT_MARGIN_M)
    rms = np.std(metrics.bandpass(true, DT, SPEED)[:, w], axis=-1)
    np.testing.assert_allclose(in_band, 100 * 0.005 / np.sqrt(2) / rms, rtol=0.05)


def test_band_edges_have_gain_one_half():
    # sosfiltfilt of a Butterworth band-pass: |H|^2, 1/2 at the -3 dB edges, ~1 mid-band.
    n = 40000
    for n_cyc, gain in [(0.05, 0.5), (1.0, 0.5), (np.sqrt(0.05 * 1.0), 1.0)]:
        s = _sine(n_cyc, n)
        out = metrics.bandpass(s, DT, SPEED)
        mid = slice(n // 4, 3 * n // 4)
        assert np.std(out[mid]) / np.std(s[mid]) == pytest.approx(gain, rel=0.02), n_cyc


def test_relative_error_of_a_phase_shift():
    # est = sin(phi + d) vs true = sin(phi): ||e|| / ||t|| = 2 |sin(d / 2)|.
    n = 20000
    d = 0.4
    true, est = _sine(0.3, n), _sine(0.3, n, phase=d)
    assert metrics.relative_error(true, est, DT, SPEED) == pytest.approx(
        200 * abs(np.sin(d / 2)), rel=1e-3
    )


def test_rms_error_ignores_means_and_counts_white_noise(roads):
    true = roads
    rng = np.random.default_rng(1)
    np.testing.assert_allclose(metrics.rms_error(true, true + 0.7, DT, SPEED), 0.0, atol=1e-9)
    w = metrics.central_window(true.shape[-1], DT, SPEED, metrics.DEFAULT_MARGIN_M)
    sd = np.std(true[:, w], axis=-1)
    est = true + 0.1 * sd[:, None] * rng.standard_normal(true.shape)
    np.testing.assert_allclose(metrics.rms_error(true, est, DT, SPEED), 10.0, rtol=0.05)


def test_margins_exclude_the_ends(roads):
    true = roads
    est = true.copy()
    k = int(round(metrics.DEFAULT_MARGIN_M / (SPEED * DT)))
    est[:, : k // 4] += 1.0  # a gross error at the very start, well inside the margin
    # rms_error is unfiltered: the window alone decides.
    np.testing.assert_allclose(metrics.rms_error(true, est, DT, SPEED), 0.0, atol=1e-9)


def test_shapes_and_all_metrics(roads):
    one = metrics.all_metrics(roads[0], 1.1 * roads[0], DT, SPEED)
    assert set(one) == set(metrics.NAMES)
    assert all(np.ndim(v) == 0 for v in one.values())
    many = metrics.all_metrics(roads, 1.1 * roads, DT, SPEED)
    assert all(v.shape == (roads.shape[0],) for v in many.values())
    assert many["relative_error"][0] == pytest.approx(one["relative_error"])


def test_bad_input_raises(roads):
    with pytest.raises(ValueError, match="shape"):
        metrics.relative_error(roads, roads[:, :-1], DT, SPEED)
    with pytest.raises(ValueError, match="NaN"):
        bad = roads.copy()
        bad[0, 5] = np.nan
        metrics.relative_error(roads, bad, DT, SPEED)
    with pytest.raises(ValueError, match="short"):
        metrics.relative_error(roads[:, :1000], roads[:, :1000], DT, SPEED)
    with pytest.raises(ValueError, match="band"):
        metrics.relative_error(roads, roads, DT, SPEED, band=(0.05, 40.0))
    with pytest.raises(ValueError, match="margin_m"):
        metrics.relative_error(roads, roads, DT, SPEED, margin_m=-1.0)


def test_bandpass_matches_scipy_definition():
    rng = np.random.default_rng(2)
    x = rng.standard_normal(5000)
    sos = scipy.signal.butter(
        4, [0.05 * SPEED, 1.0 * SPEED], btype="bandpass", fs=1 / DT, output="sos"
    )
    padlen = int(round(1 / (0.05 * SPEED * DT)))  # one period of the low band edge
    np.testing.assert_allclose(
        metrics.bandpass(x, DT, SPEED),
        scipy.signal.sosfiltfilt(sos, x - x.mean(), padlen=padlen),
        atol=1e-12,
    )


def test_out_of_band_error_is_rejected():
    # A 5 cm sine at 3 cycles/m (three times the band's top) added to the estimate is almost
    # invisible in band: the Butterworth gain there is ~1e-4, so what remains is edge leakage.
    rng = np.random.default_rng(4)
    true = vehicle.road_to_time(
        iso8608.profile("C", 140.0, 0.05, rng, n_profiles=5), 0.05, SPEED, DT
    )
    x = SPEED * DT * np.arange(true.shape[-1])
    err = metrics.relative_error(true, true + 0.05 * np.sin(2 * np.pi * 3.0 * x), DT, SPEED)
    assert np.all(err < 1.0)


def test_all_metrics_equals_the_single_functions(roads):
    est = 0.9 * roads + 0.001 * np.random.default_rng(5).standard_normal(roads.shape)
    got = metrics.all_metrics(roads, est, DT, SPEED)
    for name in metrics.NAMES:
        np.testing.assert_allclose(
            got[name], getattr(metrics, name)(roads, est, DT, SPEED), rtol=1e-12
        )
