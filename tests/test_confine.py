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

    assert amplitude(out["in"]) == pytest.approx(closed(4.0), rel=2e-3)  # measured 3e-5
    assert amplitude(out["engine"]) < 3 * closed(30.0)  # measured 0.4 x the closed form
    assert amplitude(out["engine"]) < 1e-2  # 40 dB down
    assert amplitude(out["pitch"]) < 1e-3  # 60 dB down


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
    # 1 to 50 m against the IRI of the whole road. Measured over 20 roads: -1.5 % mean
    # (sd 0.4 %); the README and docs/estimators.md quote it.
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
