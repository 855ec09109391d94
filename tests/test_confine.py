"""The estimate of a drive confined to the road's band: the filter against closed forms,
the band in time that a stretch's speeds give, and what the confinement costs the IRI of an
ISO 8608 road (against the ASTM IRI of the whole road)."""

import math

import numpy as np
import pytest

from roadest import iri, iso8608, recording, units

DT = 0.01  # a 100 Hz logger


def tone(f_hz: float, n: int = 6000) -> np.ndarray:
    return np.sin(2 * np.pi * f_hz * np.arange(n) * DT)


def amplitude(x: np.ndarray) -> float:
    core = x[1000:-1000]  # away from the filter's start and end
    return math.sqrt(2 * np.mean(core**2))


def test_confine_passes_the_band_and_removes_what_lies_outside():
    # A 4th-order Butterworth band-pass run forwards and backwards: gain |B(f)|^2 with
    # |B|^2 = 1 / (1 + ((f^2 - f0^2) / (f bw))^8) (the band-pass transform of the low-pass
    # 1 / (1 + w^8)), f0^2 = lo hi, bw = hi - lo. Closed form beside the measured gain.
    lo, hi = 0.5, 15.0
    out = recording.confine(
        {"in": tone(4.0), "engine": tone(30.0), "pitch": tone(0.05)}, DT, (lo, hi)
    )

    def closed(f):
        return 1.0 / (1.0 + ((f**2 - lo * hi) / (f * (hi - lo))) ** 8)

    assert amplitude(out["in"]) == pytest.approx(closed(4.0), rel=2e-3)  # measured 3e-9
    assert amplitude(out["engine"]) < 3 * closed(30.0)  # measured 1.0 x the closed form
    assert amplitude(out["engine"]) < 1e-2  # 40 dB down
    assert amplitude(out["pitch"]) < 1e-3  # 60 dB down


def test_confine_gives_the_same_gain_at_every_rate():
    # The band a phone is read in, 0.2 to 20 Hz, on a tone at 18 Hz near its top, logged at
    # 99.6 Hz and at 49.8 Hz: against the gain of scipy's analog Butterworth (run forwards
    # and backwards: squared) at both rates. A digital Butterworth (sosfiltfilt) keeps 0.75
    # at 99.6 Hz but 0.95 at 49.8 Hz (measured), its knee moved by the bilinear transform.
    from scipy import signal

    band, f = (0.2, 20.0), 18.0
    b, a = signal.butter(4, (2 * np.pi * band[0], 2 * np.pi * band[1]), "bandpass", analog=True)
    expected = np.abs(signal.freqs(b, a, [2 * np.pi * f])[1][0]) ** 2
    kept = {}
    for rate in (99.6, 49.8):
        n = int(60 * rate)
        x = np.sin(2 * np.pi * f * np.arange(n) / rate)
        y = recording.confine({"a1": x}, 1 / rate, band)["a1"]
        core = slice(n // 6, -n // 6)
        kept[rate] = math.sqrt(np.mean(y[core] ** 2) / np.mean(x[core] ** 2))
        sos = signal.butter(4, band, "bandpass", fs=rate, output="sos")
        digital = signal.sosfiltfilt(sos, x)
        kept[f"digital {rate}"] = math.sqrt(np.mean(digital[core] ** 2) / np.mean(x[core] ** 2))
    assert kept[99.6] == pytest.approx(expected, rel=1e-6)  # measured 2e-8
    # measured 1.0e-2: at 36 % of the rate the mirror's repeated end sample spreads the tone
    # over neighbouring bins, where the gain is steep
    assert kept[49.8] == pytest.approx(expected, rel=3e-2)
    assert kept["digital 49.8"] / kept["digital 99.6"] > 1.15  # measured 1.27


def test_confine_refuses_a_band_that_is_not_one():
    with pytest.raises(ValueError, match="0 < low < high"):
        recording.confine({"a1": tone(4.0)}, DT, (5.0, 2.0))


def test_the_band_in_time_follows_the_speeds_and_the_sensors():
    speed = np.linspace(10.0, 20.0, 1001)
    lo, hi = recording.signal_band(units.ROAD_BAND, speed, DT, ["a1"])

    def by_distance(q):  # the speed below which a share q of the distance was driven
        return np.quantile(speed, q, weights=speed, method="inverted_cdf")

    assert lo == pytest.approx(units.ROAD_BAND[0] * by_distance(0.05), rel=1e-3)
    assert hi == pytest.approx(min(units.ROAD_BAND[1] * by_distance(0.95), 20.0), rel=1e-3)
    # the wheel's sensors keep what lies above the road's band (the wheel's resonance)
    assert recording.signal_band(units.ROAD_BAND, speed, DT, ["a1", "a2"])[1] == math.inf


def test_confining_a_road_to_the_band_costs_its_iri_a_little():
    # ISO 8608 class C (waviness 2): the IRI per 100 m of the road confined to wavelengths
    # 1 to 50 m against the IRI of the whole road. Measured over the 10 roads here (80
    # sections): -1.5 % mean (sd 0.4 % per section); the README and docs/estimators.md quote it.
    rng = np.random.default_rng(1)
    dx = 0.05
    ratios = []
    for _ in range(10):
        road = iso8608.profile("C", 1000, dx, rng)
        kept = recording.confine({"r": road}, dx, units.ROAD_BAND)["r"]
        for s in range(2000, 18000, 2000):
            ratios.append(iri.iri(kept[s : s + 2000], dx) / iri.iri(road[s : s + 2000], dx))
    bias = 100 * (np.mean(ratios) - 1)
    assert -2.5 < bias < -0.5, bias


@pytest.mark.parametrize("share, floor, worst", [(0.3, 0.98, 0.03), (0.4, 0.80, 0.25)])
def test_resampling_keeps_the_top_of_the_band_wherever_the_grid_falls(share, floor, worst):
    # A sine at 30 % / 40 % of the rate (TOP_HZ is 40 % of a 50 Hz logger) recorded on a
    # clock half a step off the grid, the worst place for an interpolator: against the sine's
    # closed form at the grid's times. Linear interpolation keeps cos(pi share) (0.59, 0.31);
    # the quintic spline keeps 0.987 / 0.838 (measured), its error 1.3 % / 16 %.
    dt, n = 0.02, 3000
    f = share / dt
    time = np.arange(n) * dt
    grid = recording.TimeGrid(0.5 * dt, dt, n - 1, 0, True)
    truth = np.sin(2 * np.pi * f * grid.times)
    out = recording.resample(time, np.sin(2 * np.pi * f * time), grid)
    linear = recording.resample(time, np.sin(2 * np.pi * f * time), grid, order=1)
    core = slice(100, -100)

    def kept(x):
        return math.sqrt(np.mean(x[core] ** 2) / np.mean(truth[core] ** 2))

    assert kept(linear) == pytest.approx(math.cos(math.pi * share), rel=1e-3)
    assert kept(out) > floor
    assert kept(out - truth) < worst


def _report_at(rate_hz, a1, t, v, warp):
    import pandas as pd

    from roadest import drive, vehicle

    step = int(round(1.0 / (rate_hz * (t[1] - t[0]))))
    df = pd.DataFrame({"time": t[::step], "speed": v, "a1": a1[::step]})
    options = drive.confined_options("wiener", ["a1"])
    if warp is not None:
        options["warp"] = warp
    rep = drive.drive_report(recording.condition(df), "wiener", vehicle.PAPER_CAR, **options)
    return np.array([s["iri_m_per_km"] for s in rep.segments if not s["flag"]])


def test_a_phone_drive_gives_the_same_iri_at_50_and_100_hz():
    # A car 10 % heavier and 10 % less damped than the nominal one the estimate assumes (no
    # inverse crime) drives an ISO class C road at 25 m/s, where the road's 1 m wavelength is
    # at 25 Hz, above TOP_HZ; simulated at 1 kHz and sampled by a logger at 100 Hz and 50 Hz.
    # The default confined estimate (wiener on the continuous car) gives the same IRI per
    # 100 m at both rates: measured 0.6 % mean |difference| over 11 segments (the car's
    # mismatch costs both rates alike). Inverting the bilinear-warped car instead (exact
    # only for a Newmark recording at the logger's rate) reads 20 Hz as 50 Hz at 50 Hz: 16 %
    # apart. (The nominal car on three such roads, against the true road's ASTM IRI: -2.5 %
    # at 50 Hz, -2.7 % at 100 Hz; warped, +22.9 % and -1.0 %.)
    import dataclasses

    from roadest import vehicle

    rng = np.random.default_rng(1)
    fine, v, dx = 1e-3, 25.0, 0.05
    t = np.arange(0.0, 1200.0 / v, fine)
    road = iso8608.taper(iso8608.profile("C", v * t[-1] + 1.0, dx, rng), dx, 5.0)
    car = dataclasses.replace(vehicle.PAPER_CAR, m1=1.1 * 372.0, c1=0.9 * 3300.0)
    under_tyre = np.interp(v * t, np.arange(road.size) * dx, road)
    a1 = vehicle.simulate(car, under_tyre, fine).sensors()["a1"]
    a1 = a1 + rng.normal(0.0, 0.03 * a1.std(), a1.size)  # 30 dB of sensor noise
    fast, slow = (_report_at(r, a1, t, v, None) for r in (100.0, 50.0))
    assert fast.size == slow.size >= 8
    assert np.mean(np.abs(slow / fast - 1)) < 0.03  # measured 0.006
    warped = [_report_at(r, a1, t, v, True) for r in (100.0, 50.0)]
    assert np.mean(np.abs(warped[1] / warped[0] - 1)) > 0.08  # measured 0.16


def test_gd_n0_of_a_confined_road_undoes_the_confinement():
    """Confined to the road's band, whose upper edge (1 cycle/m) is the Gd(n0) fit band's, 20
    class C roads (ISO 8608: 256e-6 m^3) read 13 % low; with the confinement's power gain
    undone (``fit_gd_n0(gain=...)``, the report's ``weighted_gd``) they read as unconfined:
    measured mean ratio 1.0005 (allowed 1 +- 0.01, about three standard errors of the mean of
    20 ratios of sd 0.017), each within 3.0 % of its unconfined fit (allowed 6 %)."""
    rng = np.random.default_rng(3)
    roads = iso8608.profile("C", 500.0, 0.05, rng, n_profiles=20)
    confined = np.array([recording.confine({"r": r}, 0.05, units.ROAD_BAND)["r"] for r in roads])
    raw = iso8608.fit_gd_n0(roads, 0.05)
    assert np.mean(iso8608.fit_gd_n0(confined, 0.05) / raw) < 0.9  # measured 0.871

    def gain(n):
        return recording.band_gain(n, units.ROAD_BAND) ** 2

    undone = iso8608.fit_gd_n0(confined, 0.05, gain=gain)
    assert np.mean(undone / raw) == pytest.approx(1.0, abs=0.01)
    assert np.max(np.abs(undone / raw - 1)) < 0.06
    weighted = recording.weighted_gd(list(confined), 0.05, [units.ROAD_BAND] * 20)
    assert weighted == pytest.approx(np.mean(undone), rel=1e-12)
