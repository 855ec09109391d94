"""Tests of roadest.drive: the drive and profile reports as library results.

The drive here stops half-way (two stretches of 120 m at 15 m/s with a 2 s stop between),
is recorded at 1 kHz with a1 at 9.5 dB, and is estimated by ``wiener`` on the true car. The
report's geometry (stretches, reported parts, segments, the written profile) is checked
against the drive's own distances, its IRI against the true road's IRI (ASTM E1926,
roadest.iri) over the same reported parts, and its JSON against the keys the README quotes.
"""

import json
import math

import numpy as np
import pytest

from roadest import drive, estimators, iri, iso8608, noise, recording, vehicle

DT, DX, V = 1e-3, 0.05, 15.0


@pytest.fixture(scope="module")
def stop_drive():
    """A drive that stops for 2 s after 8 s (120 m), then drives 8 s more; its true road."""
    rng = np.random.default_rng(11)
    t = np.arange(0.0, 18.0, DT)
    v = np.where((t >= 8.0) & (t < 10.0), 0.0, V)
    x = recording.distance_from_speed(v, DT)
    road = iso8608.taper(iso8608.profile("C", x[-1] + 1.0, DX, rng), DX, 5.0)
    under_tyre = np.interp(x, np.arange(road.size) * DX, road)
    a1 = vehicle.simulate(vehicle.PAPER_CAR, under_tyre, DT).sensors()["a1"]
    import pandas as pd

    df = pd.DataFrame({"time": t, "speed": v, "a1": noise.add_noise(a1, 9.5, rng)})
    rec = recording.condition(df, label="stop drive")
    return rec, road, drive.drive_report(rec, "wiener", vehicle.PAPER_CAR, label="stop drive")


def test_stretches_stops_and_reported_parts_follow_the_drive(stop_drive):
    rec, _, rep = stop_drive
    assert [s["estimated"] for s in rep.stretches] == [True, True]
    assert len(rep.stops) == 1
    (stop,) = rep.stops
    assert stop["start_s"] == pytest.approx(8.0, abs=DT) and stop["end_s"] == pytest.approx(
        10.0 - DT, abs=DT
    )
    assert stop["at_m"] == pytest.approx(8.0 * V, abs=V * DT)
    for s in rep.stretches:  # every stretch reports its length less the margins at each end
        assert s["reported_from_m"] == pytest.approx(s["start_m"] + recording.MARGIN_M, abs=DX)
        assert s["reported_to_m"] == pytest.approx(s["end_m"] - recording.MARGIN_M, abs=DX)
        assert s["mean_speed_m_s"] == pytest.approx(V, rel=1e-3)
    expected = sum(s["reported_to_m"] - s["reported_from_m"] for s in rep.stretches)
    assert rep.summary["length_m"] == pytest.approx(expected, abs=1e-6)
    # segments run from the first reported metre to the last; the one over the stop is flagged
    assert rep.segments[0]["start_m"] == pytest.approx(rep.stretches[0]["reported_from_m"])
    assert rep.segments[-1]["end_m"] == pytest.approx(rep.stretches[-1]["reported_to_m"])
    gap = (rep.stretches[0]["reported_to_m"], rep.stretches[1]["reported_from_m"])
    over_gap = [r for r in rep.segments if r["start_m"] < gap[1] and r["end_m"] > gap[0]]
    assert over_gap and all("not estimated" in r["flag_reason"] for r in over_gap)
    not_estimated = sum(r["end_m"] - r["start_m"] - r["covered_m"] for r in over_gap)
    assert not_estimated == pytest.approx(gap[1] - gap[0], abs=2 * DX)
    assert gap[1] - gap[0] == pytest.approx(2 * recording.MARGIN_M, abs=2 * DX)


def test_profile_columns_cover_each_stretch_with_its_margins(stop_drive):
    rec, _, rep = stop_drive
    cols = rep.profile_columns()
    d, reported = cols["distance_m"], cols["reported"]
    assert d.size == cols["elevation_m"].size == reported.size
    for s in rep.stretches:
        inside = (d >= s["start_m"] - DX) & (d <= s["end_m"] + DX)
        assert d[inside].min() == pytest.approx(s["start_m"], abs=DX)
        assert d[inside & reported].min() == pytest.approx(s["reported_from_m"], abs=1e-9)
        assert d[inside & reported].max() == pytest.approx(s["reported_to_m"], abs=1e-9)
    assert rep.profile_metadata()["dx_m"] == repr(DX)


def test_iri_against_the_true_road_over_the_reported_parts(stop_drive):
    _, road, rep = stop_drive
    true_pieces = []
    for s in rep.stretches:
        k0, k1 = int(round(s["reported_from_m"] / DX)), int(round(s["reported_to_m"] / DX)) + 1
        true_pieces.append(road[k0:k1])
    true_iri = np.mean(np.concatenate([iri.rectified_slope(p, DX) for p in true_pieces])) * 1e3
    err = abs(rep.summary["iri_m_per_km"] - true_iri) / true_iri
    print(f"IRI {rep.summary['iri_m_per_km']:.3f} against the true {true_iri:.3f} m/km: {err:.2%}")
    assert err < 0.03  # measured 0.81 %


def test_json_keys_and_strict_values(stop_drive):
    _, _, rep = stop_drive
    out = json.loads(rep.to_json())
    assert list(out) == [  # as the README quotes them
        "estimator",
        "gd_n0",
        "iso_class",
        "iri_m_per_km",
        "reported_m",
        "segment_m",
        "segment",
        "recording",
        "stretches",
        "stops",
        "segments",
        "sections",
        "car_notes",
        "calibrated",
        "calibration",
        "calibration_note",
    ]
    assert out["recording"]["rows"] == 18000 and out["recording"]["speed_source"] == "column speed"
    assert out["segment"] == {"length": recording.SEGMENT_M, "unit": "m"}
    assert set(out["stretches"][0]["identified"]) <= set(drive.IDENTIFIED)
    assert out["segments"] == drive.json_ready(list(rep.segments))
    assert drive.json_ready({"a": (math.nan, np.float64(2.5), math.inf)}) == {
        "a": [None, 2.5, None]
    }


def test_geojson_needs_positions(stop_drive):
    _, _, rep = stop_drive
    assert not rep.has_positions and rep.lines == ()
    with pytest.raises(ValueError, match="positions"):
        rep.geojson()


def test_refusals_are_value_errors(stop_drive):
    rec, _, _ = stop_drive
    oracles = [n for n in estimators.NAMES if estimators.is_oracle(n)]
    if oracles:
        with pytest.raises(ValueError, match="oracle"):
            drive.drive_report(rec, oracles[0], vehicle.PAPER_CAR)
    needs_more = [n for n in estimators.NAMES if set(estimators.get(n).sensors) - {"a1"}]
    if needs_more:
        with pytest.raises(ValueError, match="lacks"):
            drive.drive_report(rec, needs_more[0], vehicle.PAPER_CAR)
    with pytest.raises(ValueError, match="segment unit"):
        drive.drive_report(rec, "wiener", vehicle.PAPER_CAR, 1, "km")


def test_nothing_estimated_carries_the_skipped_stretches():
    t = np.arange(0.0, 3.0, DT)  # 45 m: shorter than the 60 m a stretch needs
    rng = np.random.default_rng(0)
    import pandas as pd

    rec = recording.condition(
        pd.DataFrame({"time": t, "a1": rng.standard_normal(t.size)}), speed=V, label="short"
    )
    with pytest.raises(drive.NothingEstimated, match="no stretch of short") as info:
        drive.drive_report(rec, "wiener", vehicle.PAPER_CAR, label="short")
    (st,) = info.value.skipped
    assert st.length_m == pytest.approx(V * (t[-1] - t[0]), rel=1e-9) and "60 m" in st.reason


def test_profile_report_iri_and_segments_match_the_astm_computation():
    rng = np.random.default_rng(5)
    y = iso8608.profile("B", 250.0, DX, rng)
    x = np.arange(y.size) * DX
    rep = drive.profile_report(x, y, 100.0, source="b.csv")
    assert rep.summary["iri_m_per_km"] == pytest.approx(iri.iri(y, DX), rel=1e-9)
    edges, values = iri.iri_segments(y, DX, 100.0)
    np.testing.assert_allclose([r["start_m"] for r in rep.segments], edges[:-1], atol=1e-6)
    np.testing.assert_allclose([r["iri_m_per_km"] for r in rep.segments], values, rtol=1e-9)
    out = json.loads(drive.profile_report(x, y, 0.05, "mi", source="b.csv").to_json())
    assert list(out)[:4] == ["profile", "format", "channel", "dx_m"]
    assert out["segment_m"] == pytest.approx(0.05 * 1609.344, rel=1e-12)  # international mile
    assert out["segment"] == {"length": 0.05, "unit": "mi"}
