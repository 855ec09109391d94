"""Tests of roadest.recording: real recordings at a varying speed, positions, segments.

The acceptance tests simulate here, independently of ``roadest simulate``, a drive whose
speed varies between 10 and 20 m/s: an ISO 8608 class C road (roadest.iso8608.profile), the
position x(t) integrated in closed form from the speed trace, the road sampled at each
instant's position, the paper's car driven over it by roadest.vehicle.simulate at dt = 1 ms,
and a1, a2 and deflection with white noise at 9.5 dB (roadest.noise.add_noise). The
recording then goes through ``roadest estimate --json`` with its default estimator and the
nominal car, and the IRI per 100 m segment is compared with the IRI of the *true spatial
profile* over the same segments (roadest.iri.iri_segments from the report's first metre,
the golden car run continuously as the report does).

Positions are built along a gentle curve with Vincenty's direct geodesic formula on WGS84
(written here, checked against the published Flinders Peak - Buninyong example), which also
checks roadest.recording.wgs84_distance.

Measured when these tests were written (a1, a2, deflection at 9.5 dB, ``adaptive``): on the
drives of seeds 1 to 8, mean |IRI error| per 100 m segment 1.1 % on average (0.44 % and
0.33 % for the seeds tested below, 3.1 % on the worst road) with the band speed, against
4.8 % (m1 identified 11 % low) with the stretch's mean speed; the lat/lon route, with fixes
at 10 Hz or 1 Hz held between updates, agreed with the speed column within 0.5 % per
segment (0.094 % at most for the seed and the 10 Hz fixes tested below).
"""

import json
import math

import numpy as np
import pandas as pd
import pytest

from roadest import cli, iri, iso8608, noise, recording, vehicle
from roadest import drive as roadest_drive
from roadest.units import ROAD_BAND

DT = 1e-3
DX = 0.05
WGS84_A = 6378137.0
WGS84_F = 1 / 298.257223563


# --------------------------------------------------------------------------- Vincenty (reference)


def vincenty_direct(lat, lon, azimuth, s):
    """Vincenty (1975) direct geodesic problem on WGS84: the point ``s`` m from (lat, lon)
    (degrees) at initial azimuth ``azimuth`` (degrees from north). Returns (lat, lon, azimuth
    at the end), degrees."""
    a, f = WGS84_A, WGS84_F
    b = a * (1 - f)
    phi1, alpha1 = math.radians(lat), math.radians(azimuth)
    sa1, ca1 = math.sin(alpha1), math.cos(alpha1)
    tu1 = (1 - f) * math.tan(phi1)
    cu1 = 1 / math.sqrt(1 + tu1 * tu1)
    su1 = tu1 * cu1
    sigma1 = math.atan2(tu1, ca1)
    salpha = cu1 * sa1
    c2a = 1 - salpha * salpha
    u2 = c2a * (a * a - b * b) / (b * b)
    A = 1 + u2 / 16384 * (4096 + u2 * (-768 + u2 * (320 - 175 * u2)))
    B = u2 / 1024 * (256 + u2 * (-128 + u2 * (74 - 47 * u2)))
    sigma = s / (b * A)
    for _ in range(200):
        c2sm = math.cos(2 * sigma1 + sigma)
        ss, cs = math.sin(sigma), math.cos(sigma)
        ds = (
            B
            * ss
            * (
                c2sm
                + B
                / 4
                * (
                    cs * (-1 + 2 * c2sm * c2sm)
                    - B / 6 * c2sm * (-3 + 4 * ss * ss) * (-3 + 4 * c2sm * c2sm)
                )
            )
        )
        new = s / (b * A) + ds
        if abs(new - sigma) < 1e-14:
            sigma = new
            break
        sigma = new
    c2sm = math.cos(2 * sigma1 + sigma)
    ss, cs = math.sin(sigma), math.cos(sigma)
    x = su1 * ss - cu1 * cs * ca1
    phi2 = math.atan2(su1 * cs + cu1 * ss * ca1, (1 - f) * math.hypot(salpha, x))
    lam = math.atan2(ss * sa1, cu1 * cs - su1 * ss * ca1)
    C = f / 16 * c2a * (4 + f * (4 - 3 * c2a))
    L = lam - (1 - C) * f * salpha * (sigma + C * ss * (c2sm + C * cs * (-1 + 2 * c2sm * c2sm)))
    alpha2 = math.atan2(salpha, -x)
    return math.degrees(phi2), lon + math.degrees(L), math.degrees(alpha2)


def dms(d, m, s):
    sign = -1 if d < 0 else 1
    return sign * (abs(d) + m / 60 + s / 3600)


def test_vincenty_reproduces_the_published_flinders_peak_example():
    """Geoscience Australia's worked example of Vincenty's direct formula (GRS80 = WGS84 to
    0.1 mm here): Flinders Peak, azimuth 306 52 05.37, 54972.271 m -> Buninyong."""
    lat, lon, az2 = vincenty_direct(
        dms(-37, 57, 3.72030), dms(144, 25, 29.52440), dms(306, 52, 5.37), 54972.271
    )
    assert lat == pytest.approx(dms(-37, 39, 10.15610), abs=2e-4 / 3600)
    assert lon == pytest.approx(dms(143, 55, 35.38390), abs=2e-4 / 3600)
    assert (az2 + 180) % 360 == pytest.approx(dms(127, 10, 25.07), abs=0.02 / 3600)


@pytest.mark.parametrize("lat", [-60.0, 0.0, 37.5, 88.0])
@pytest.mark.parametrize("azimuth", [0.0, 45.0, 90.0, 200.0])
@pytest.mark.parametrize("s", [1.0, 30.0, 1000.0])
def test_wgs84_distance_matches_the_geodesic(lat, azimuth, s):
    lat2, lon2, _ = vincenty_direct(lat, 10.0, azimuth, s)
    d = recording.wgs84_distance(lat, 10.0, lat2, lon2)
    assert d == pytest.approx(s, rel=1e-6)


def test_wgs84_distance_across_the_antimeridian():
    lat2, lon2, _ = vincenty_direct(10.0, 179.9999, 90.0, 50.0)
    assert lon2 > 180
    assert recording.wgs84_distance(10.0, 179.9999, lat2, lon2 - 360) == pytest.approx(50, rel=1e-6)


# --------------------------------------------------------------------------- the drive


def speed_trace(t, mean=15.0, amp=5.0, period=20.0):
    """v(t) = mean + amp sin(2 pi t / P) and its closed-form integral x(t)."""
    w = 2 * np.pi / period
    return mean + amp * np.sin(w * t), mean * t + amp / w * (1 - np.cos(w * t))


def drive(seed, duration=33.0, road_class="C", snr_db=9.5):
    """A simulated drive between 10 and 20 m/s: (recording DataFrame, true profile at DX)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration / DT)) + 1) * DT
    v, x = speed_trace(t)
    profile = iso8608.taper(iso8608.profile(road_class, x[-1] + 1.0, DX, rng), DX, 5.0)
    road_t = np.interp(x, np.arange(profile.size) * DX, profile)  # the road under the tyre
    resp = vehicle.simulate(vehicle.PAPER_CAR, road_t, DT).sensors()
    df = pd.DataFrame({"time": t})
    for s in ("a1", "a2", "deflection"):
        df[s] = noise.add_noise(resp[s], snr_db, rng)
    df["speed"] = v
    return df, profile, x


def true_segment_iri(profile, result):
    """IRI of the true profile over the report's segments (continuous golden car from the
    report's first metre, averaged per segment)."""
    segs = result["segments"]
    k0 = int(round(segs[0]["start_m"] / DX))
    k1 = int(round(segs[-1]["end_m"] / DX)) + 1
    edges, values = iri.iri_segments(profile[k0:k1], DX, result["segment_m"])
    return edges + k0 * DX, values


def run_json(capsys, argv):
    status = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    return json.loads(captured.out), captured.err


@pytest.fixture(scope="module")
def drive1():
    return drive(1)


def estimate_drive_json(capsys, df, tmp_path, name="drive.parquet", extra=()):
    path = tmp_path / name
    if path.suffix == ".csv":
        df.to_csv(path, index=False)
    else:
        df.to_parquet(path, index=False)
    return run_json(capsys, ["estimate", path, "--json", *extra])


@pytest.mark.parametrize("seed", [1, 2])
def test_varying_speed_iri_per_segment_within_5_percent(tmp_path, capsys, seed):
    df, profile, x = drive(seed)
    assert df["speed"].min() == pytest.approx(10, abs=0.01)
    assert df["speed"].max() == pytest.approx(20, abs=0.01)
    result, _ = estimate_drive_json(capsys, df, tmp_path)
    assert result["estimator"] == cli.DEFAULT_ESTIMATOR == "adaptive"
    (stretch,) = result["stretches"]  # what the default estimator identified is reported
    assert set(stretch["identified"]) >= {"m1", "k1", "c1"}
    assert result["recording"]["speed_source"] == "column speed"
    segs = result["segments"]
    assert segs[0]["start_m"] == pytest.approx(recording.MARGIN_M, abs=DX)
    assert segs[-1]["end_m"] == pytest.approx(x[-1] - recording.MARGIN_M, abs=DX)
    edges, truth = true_segment_iri(profile, result)
    np.testing.assert_allclose([s["start_m"] for s in segs], edges[:-1], atol=1e-6)
    full = [i for i, s in enumerate(segs) if not s["flag"]]
    assert len(full) >= 4
    est = np.array([segs[i]["iri_m_per_km"] for i in full])
    err_pct = 100 * np.abs(est - truth[full]) / truth[full]
    print(
        f"seed {seed}: |IRI error| per 100 m segment {np.round(err_pct, 2)}, mean {err_pct.mean():.2f} %"
    )
    assert err_pct.mean() <= 1.5  # measured 0.44 % (seed 1) and 0.33 % (seed 2)
    # the class of every segment is the truth's or a neighbour (100 m Welch fits scatter)
    for i in full:
        gd_true = iso8608.fit_gd_n0(profile[int(round(segs[i]["start_m"] / DX)) :][:2001], DX)
        true_cls = iso8608.classify(gd_true)
        assert abs(ord(segs[i]["iso_class"]) - ord(true_cls)) <= 1
    # mean speed per segment: the segment's length over the time the true trace takes
    t = df["time"].to_numpy()
    for s in segs:
        ta, tb = np.interp([s["start_m"], s["end_m"]], x, t)
        assert s["mean_speed_m_s"] == pytest.approx(
            (s["end_m"] - s["start_m"]) / (tb - ta), rel=1e-3
        )


def test_mean_speed_would_bias_adaptive_the_band_speed_does_not(drive1):
    """The design's measurement: passing the stretch's mean speed to ``adaptive`` biases m1
    low on a 10-20 m/s drive (the upper band 2.83 V Hz is then empty while the car is slower);
    the band speed (distance 5 % quantile) does not."""
    from roadest import estimators

    df, _, _ = drive1
    obs = {s: df[s].to_numpy() for s in ("a1", "a2", "deflection")}
    v = df["speed"].to_numpy()
    m1 = {}
    for label, speed in (("mean", v.mean()), ("band", recording.band_speed(v))):
        _, info = estimators.estimate_with_info("adaptive", obs, DT, speed, vehicle.PAPER_CAR)
        m1[label] = float(info["m1"]) / vehicle.PAPER_CAR.m1 - 1
    print(f"m1 error: mean speed {m1['mean']:+.1%}, band speed {m1['band']:+.1%}")
    assert abs(m1["band"]) < abs(m1["mean"])
    assert abs(m1["band"]) < 0.05


def gps_positions(t, x, rate_hz=10.0, lat0=48.137, lon0=11.575, bearing0=30.0, turn_deg_per_m=0.05):
    """Positions along a gentle curve (the bearing turns by ``turn_deg_per_m``), one fix every
    1 / rate_hz s held on the rows between fixes, each fix a Vincenty step from the last."""
    fix_rows = np.flatnonzero(np.diff(np.floor(t * rate_hz), prepend=-1) > 0)
    lat = np.empty(t.size)
    lon = np.empty(t.size)
    p, q, s_prev = lat0, lon0, 0.0
    fixes = []
    for i in fix_rows:
        step = x[i] - s_prev
        if step > 0:
            p, q, _ = vincenty_direct(p, q, bearing0 + turn_deg_per_m * (s_prev + step / 2), step)
        fixes.append((t[i], p, q, x[i]))
        s_prev = x[i]
    idx = np.searchsorted(fix_rows, np.arange(t.size), side="right") - 1
    fx = np.array(fixes)
    lat[:] = fx[idx, 1]
    lon[:] = fx[idx, 2]
    return lat, lon, fx


def test_positions_give_the_speed_column_result(drive1, tmp_path, capsys):
    df, _, x = drive1
    t = df["time"].to_numpy()
    lat, lon, fixes = gps_positions(t, x)
    by_speed, _ = estimate_drive_json(capsys, df, tmp_path, "speed.parquet")
    pos_df = df.drop(columns="speed").assign(lat=lat, lon=lon)
    geo = tmp_path / "segments.geojson"
    by_pos, _ = estimate_drive_json(capsys, pos_df, tmp_path, "pos.csv", ["--report", geo])
    assert by_pos["recording"]["speed_source"] == "positions"
    a, b = by_speed["segments"], by_pos["segments"]
    assert len(a) == len(b)
    for sa, sb in zip(a, b):
        assert sb["start_m"] == pytest.approx(sa["start_m"], abs=0.1)
        assert sb["end_m"] == pytest.approx(sa["end_m"], abs=0.1)
        assert sb["iri_m_per_km"] == pytest.approx(sa["iri_m_per_km"], rel=0.003)  # 0.094 %
        assert sb["iso_class"] == sa["iso_class"]
    rel = [abs(sb["iri_m_per_km"] / sa["iri_m_per_km"] - 1) for sa, sb in zip(a, b)]
    print(f"lat/lon against the speed column: max IRI difference {max(rel):.3%}")
    # positions of the segment ends: where the fixes put that distance
    fs, flat, flon = fixes[:, 3], fixes[:, 1], fixes[:, 2]
    for s in b:
        lat_a = np.interp(s["start_m"], fs, flat)
        lon_a = np.interp(s["start_m"], fs, flon)
        assert recording.wgs84_distance(lat_a, lon_a, s["start_lat"], s["start_lon"]) < 0.5
    # GeoJSON: one LineString per segment, [lon, lat], in order along the segment
    gj = json.loads(geo.read_text())
    assert gj["type"] == "FeatureCollection"
    assert len(gj["features"]) == len(b)
    for feat, s in zip(gj["features"], b):
        assert feat["geometry"]["type"] == "LineString"
        coords = np.array(feat["geometry"]["coordinates"])
        assert coords[0] == pytest.approx([s["start_lon"], s["start_lat"]])
        assert coords[-1] == pytest.approx([s["end_lon"], s["end_lat"]])
        steps = recording.wgs84_distance(
            coords[:-1, 1], coords[:-1, 0], coords[1:, 1], coords[1:, 0]
        )
        along = np.sum(steps)
        assert along == pytest.approx(s["end_m"] - s["start_m"], rel=0.01)
        assert feat["properties"]["iri_m_per_km"] == pytest.approx(s["iri_m_per_km"])


def test_a_drive_with_a_stop(tmp_path, capsys):
    """Slow to a stop for 3 s mid-drive: two stretches, the stop and the margins around it
    left out and reported, the segment that holds them flagged, the rest within 5 %."""
    rng = np.random.default_rng(7)
    t = np.arange(int(32.0 / DT) + 1) * DT
    # 15 m/s, a cosine ramp down to 0 from 10 to 13 s, stopped to 16 s, back up by 19 s
    ramp = lambda u: 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0, 1))  # noqa: E731
    v = 15 * (1 - ramp((t - 10) / 3) + ramp((t - 16) / 3))
    x = np.concatenate([[0], np.cumsum(0.5 * (v[1:] + v[:-1]) * DT)])
    profile = iso8608.taper(iso8608.profile("C", x[-1] + 1, DX, rng), DX, 5.0)
    resp = vehicle.simulate(
        vehicle.PAPER_CAR, np.interp(x, np.arange(profile.size) * DX, profile), DT
    )
    df = pd.DataFrame({"time": t, "speed_kmh": 3.6 * v})
    for s, sig in resp.sensors().items():
        df[s] = noise.add_noise(sig, 9.5, rng)
    result, _ = estimate_drive_json(capsys, df, tmp_path)
    est = [s for s in result["stretches"] if s["estimated"]]
    assert len(est) == 2
    assert len(result["stops"]) == 1
    stop = result["stops"][0]
    assert 10 < stop["start_s"] < 13 < 16 < stop["end_s"] < 19
    gap = (est[0]["reported_to_m"], est[1]["reported_from_m"])
    assert gap[1] - gap[0] >= 2 * recording.MARGIN_M
    errors = []
    for s in result["segments"]:
        overlaps = s["start_m"] < gap[1] and s["end_m"] > gap[0]
        assert s["flag"] == (overlaps or s["end_m"] - s["start_m"] < 99), s
        if overlaps:
            assert "not estimated" in s["flag_reason"]
            assert s["covered_m"] < s["end_m"] - s["start_m"] - 1
        elif not s["flag"]:
            k0 = int(round(est[0 if s["end_m"] <= gap[0] else 1]["reported_from_m"] / DX))
            k1 = int(round(s["end_m"] / DX)) + 1
            edges, vals = iri.iri_segments(profile[k0:k1], DX, 100.0)
            j = int(np.argmin(np.abs(edges[:-1] + k0 * DX - s["start_m"])))
            errors.append(abs(s["iri_m_per_km"] / vals[j] - 1))
    assert errors and np.mean(errors) < 0.04  # measured 1.31 % (worst segment 1.90 %)


# --------------------------------------------------------------------------- conditioning units


def test_time_grid_resamples_jitter_and_dropped_samples():
    rng = np.random.default_rng(3)
    t = np.arange(2000) * 0.01 + rng.uniform(-0.0008, 0.0008, 2000)  # 100 Hz, +-8 % jitter
    t = np.delete(t, [500, 501])  # two dropped samples: one step of 3 dt
    g = recording.time_grid(t)
    assert g.dt == pytest.approx(0.01, rel=0.01)
    assert g.resampled
    assert g.irregular >= 1
    # a signal known in closed form survives the resampling (linear interpolation error)
    y = np.sin(2 * np.pi * 1.0 * t)
    z = recording.resample(t, y, g)
    np.testing.assert_allclose(z, np.sin(2 * np.pi * g.times), atol=3e-3)


def test_time_grid_keeps_an_exact_grid():
    t = np.arange(500) * 0.002
    g = recording.time_grid(t)
    assert not g.resampled and g.n == 500 and g.rate_hz == pytest.approx(500)
    y = np.arange(500.0)
    assert recording.resample(t, y, g) is not y
    np.testing.assert_array_equal(recording.resample(t, y, g), y)


@pytest.mark.parametrize(
    "times, words",
    [
        (
            np.r_[np.arange(100) * 0.01, 0.985, np.arange(101, 200) * 0.01],
            ("strictly increasing", "row 100"),
        ),
        (
            np.r_[np.arange(100) * 0.01, 1.5 + np.arange(100) * 0.01],
            ("gap", "t = 0.99", "5 median steps"),
        ),
        (np.arange(100) * 0.04, ("25 Hz", "40 to 2000 Hz")),
        (np.arange(100) * 1e-4, ("1e+04 Hz", "40 to 2000 Hz")),
    ],
)
def test_time_grid_errors(times, words):
    with pytest.raises(ValueError) as exc:
        recording.time_grid(times)
    for w in words:
        assert w in str(exc.value)


@pytest.mark.parametrize("rate_hz", [100.0, 1000.0])
def test_to_distance_grid_keeps_short_wavelengths(rate_hz):
    """A 0.5 m sinusoid in space, driven at 10 to 20 m/s and sampled in time at ``rate_hz``
    (below its Nyquist: 40 Hz at 20 m/s), comes back on the distance grid as the closed form
    sin(2 pi x / 0.5) (linear interpolation alone would keep sinc^2(0.3) = 74 % of its
    amplitude at 100 Hz and 15 m/s)."""
    t = np.arange(int(20 * rate_hz) + 1) / rate_hz
    _, x = speed_trace(t)
    road_t = np.sin(2 * np.pi * x / 0.5)
    k0, y = recording.to_distance_grid(x, road_t, DX)
    xg = (k0 + np.arange(y.size)) * DX
    mid = (xg > 10) & (xg < xg[-1] - 10)
    np.testing.assert_allclose(y[mid], np.sin(2 * np.pi * xg[mid] / 0.5), atol=0.02)  # 0.0065


def test_offset_removed_and_reported():
    t = np.arange(3000) * 0.01
    df = pd.DataFrame({"time": t, "a1": 9.81 + np.sin(t), "speed": 15.0})
    rec = recording.condition(df)
    assert rec.offsets["a1"] == pytest.approx(np.mean(9.81 + np.sin(t)))
    assert np.mean(rec.sensors["a1"]) == pytest.approx(0, abs=1e-12)


def test_distance_from_speed_closed_form():
    t = np.arange(40001) * 1e-3
    v, x = speed_trace(t)
    np.testing.assert_allclose(recording.distance_from_speed(v, 1e-3), x, atol=1e-5)


def test_band_speed_is_a_distance_quantile():
    # half the time at 10 m/s, half at 20: 1/3 of the distance at 10 m/s
    v = np.r_[np.full(1000, 10.0), np.full(1000, 20.0)]
    assert recording.band_speed(v, 0.05) == 10.0
    assert recording.band_speed(v, 0.30) == 10.0
    assert recording.band_speed(v, 0.40) == 20.0
    assert recording.band_speed(np.full(10, 15.0)) == 15.0


def test_speed_from_held_gps_fixes():
    """1 Hz fixes held on every row of a 100 Hz log, along a straight line at constant speed:
    the speed comes back (away from the ends), the path length is the geodesic's."""
    t = np.arange(3001) * 0.01
    x = 12.0 * t
    lat, lon, fixes = gps_positions(t, x, rate_hz=1.0, turn_deg_per_m=0.0)
    fx = recording.position_fixes(t, lat, lon)
    assert fx.time.size == fixes.shape[0] == 31
    np.testing.assert_allclose(fx.distance, fixes[:, 3], rtol=1e-6, atol=1e-6)
    g = recording.time_grid(t)
    v = recording.speed_from_positions(g, fx)
    assert np.all(np.abs(v[100:-100] - 12.0) < 1e-3)


def test_positions_that_never_change():
    """Standing positions give no speed (an error), but with a speed column they are only
    the segments' coordinates."""
    t = np.arange(3000) * 0.01
    df = pd.DataFrame({"time": t, "a1": np.sin(t), "lat": 48.0, "lon": 11.0})
    with pytest.raises(ValueError, match="never change"):
        recording.condition(df)
    rec = recording.condition(df.assign(speed=12.0))
    assert rec.speed_source == "column speed"
    assert rec.fixes.at([5.0]) == ([48.0], [11.0])


def test_find_stretches_and_stops():
    t = np.arange(1000) * 0.1
    v = np.r_[np.full(300, 10.0), np.zeros(100), np.full(20, 10.0), np.zeros(80), np.full(500, 8.0)]
    x = recording.distance_from_speed(v, 0.1)
    stretches, stops = recording.find_stretches(t, v, x)
    assert [(s.start, s.stop) for s in stretches] == [(0, 300), (400, 420), (500, 1000)]
    assert stretches[0].reason is None and stretches[2].reason is None
    assert "needs 60 m" in stretches[1].reason
    np.testing.assert_allclose(
        [(s["start_s"], s["end_s"]) for s in stops], [(30.0, 39.9), (42.0, 49.9)], atol=1e-9
    )


def test_segment_records_match_iri_segments_on_one_piece():
    """One piece: the records' IRI are those of roadest.iri.iri_segments (the golden car run
    continuously, its rectified slope averaged per segment), Gd(n0) that of fit_gd_n0."""
    rng = np.random.default_rng(11)
    y = iso8608.profile("D", 430.0, DX, rng)
    recs = recording.segment_records([recording.Piece(20.0, y)], DX, 100.0)
    edges, values = iri.iri_segments(y, DX, 100.0)
    assert [r["start_m"] for r in recs] == pytest.approx(list(20.0 + edges[:-1]))
    assert [r["iri_m_per_km"] for r in recs] == pytest.approx(list(values), rel=1e-12)
    assert recs[0]["gd_n0"] == pytest.approx(float(iso8608.fit_gd_n0(y[:2001], DX)), rel=1e-12)
    assert [r["flag"] for r in recs] == [False] * 4 + [True]
    assert recs[-1]["flag_reason"].startswith("short: 30.0 m")


def test_segment_over_a_gap_is_flagged_and_uses_the_estimated_parts():
    rng = np.random.default_rng(12)
    y = iso8608.profile("C", 200.0, DX, rng)
    a, b = y[:1201], y[2001:]  # 0-60 m and 100-200 m, a hole between
    recs = recording.segment_records(
        [recording.Piece(0.0, a), recording.Piece(100.0, b)], DX, 100.0
    )
    assert len(recs) == 2
    assert recs[0]["flag"] and "40.0 m not estimated" in recs[0]["flag_reason"]
    assert recs[0]["covered_m"] == pytest.approx(60.0)
    ra = iri.rectified_slope(a, DX)
    assert recs[0]["iri_m_per_km"] == pytest.approx(1000 * ra.mean(), rel=1e-12)
    assert not recs[1]["flag"]


def test_segment_length_units():
    assert recording.segment_length(0.1, "mi") == pytest.approx(160.9344)
    assert recording.segment_length(100, "m") == 100.0
    with pytest.raises(ValueError, match="m, mi"):
        recording.segment_length(1, "km")
    with pytest.raises(ValueError, match="> 0"):
        recording.segment_length(-1, "m")


def test_segments_in_miles(tmp_path, capsys, drive1):
    df, _, _ = drive1
    result, _ = estimate_drive_json(
        capsys, df, tmp_path, extra=["--segment", "0.1", "--segment-unit", "mi"]
    )
    segs = result["segments"]
    assert result["segment_m"] == pytest.approx(160.9344)
    assert segs[1]["start_m"] - segs[0]["start_m"] == pytest.approx(160.9344, abs=1e-5)


def test_geojson_structure():
    recs = [{"start_m": 0.0, "iri_m_per_km": 3.0}]
    gj = recording.geojson(recs, [[[11.0, 48.0], [11.001, 48.001]]])
    assert gj["features"][0]["geometry"] == {
        "type": "LineString",
        "coordinates": [[11.0, 48.0], [11.001, 48.001]],
    }
    assert gj["features"][0]["properties"] == recs[0]
    with pytest.raises(ValueError, match="positions"):
        recording.geojson(recs, [])


def test_positions_at_1_hz_give_the_speed_column_result(drive1, tmp_path, capsys):
    """README ("How far to trust it"): "giving the positions at 10 Hz or 1 Hz instead of the
    speed column changed the IRI per segment by 0.5 % at most (0.49 % at 1 Hz)": the 1 Hz case
    (the 10 Hz one is test_positions_give_the_speed_column_result). Measured 0.49 % at most on
    this drive: held to twice that."""
    df, _, x = drive1
    lat, lon, _ = gps_positions(df["time"].to_numpy(), x, rate_hz=1.0)
    by_speed, _ = estimate_drive_json(capsys, df, tmp_path, "speed.parquet")
    pos = df.drop(columns="speed").assign(lat=lat, lon=lon)
    by_pos, _ = estimate_drive_json(capsys, pos, tmp_path, "pos1hz.parquet")
    assert by_pos["recording"]["speed_source"] == "positions"
    a, b = by_speed["segments"], by_pos["segments"]
    assert len(a) == len(b)
    rel = [abs(sb["iri_m_per_km"] / sa["iri_m_per_km"] - 1) for sa, sb in zip(a, b)]
    print(f"1 Hz positions against the speed column: max IRI difference {max(rel):.3%}")
    assert max(rel) < 0.01  # measured 0.0049


def test_a1_for_an_estimator_that_reads_above_the_band_is_confined_below_only():
    """``adaptive`` identifies the car from the wheel's resonance and reads a1's noise floor
    at the top of the recorded band: its a1 keeps what lies above the road's band, the
    spectral estimators' a1 does not."""
    speed = np.full(1001, 15.0)
    low, high = recording.signal_band(ROAD_BAND, speed, 1e-3, ["a1"], top=False)
    assert (low, high) == (pytest.approx(ROAD_BAND[0] * 15.0), math.inf)
    assert roadest_drive.confined_options("adaptive", ["a1"]) == {"signal_top": False}
    assert roadest_drive.confined_options("wiener", ["a1"]) == {
        "noise_band_hz": "none",
        "warp": False,
    }
    assert roadest_drive.confined_options("adaptive", ["a1", "a2"]) == {}


def test_a_position_jump_is_bridged_at_the_speed_around_it():
    """Steps of 1 s at 15 m/s, then a fix 950 m away 5 s later, then 16 m/s: the jump
    becomes 5 s at the mean speed of the 5 s before and after it (15 and 16 m/s over 5 s
    each: 15.5 m/s, so 77.5 m); a logger that spreads the jump over many steps on the sensor's
    clock makes one jump of them; a drive without a step faster than 70 m/s is unchanged."""
    from roadest.conditioning import bridge_jumps

    dt = np.r_[np.ones(6), 5.0, np.ones(6)]
    apart = np.r_[np.full(6, 15.0), 950.0, np.full(6, 16.0)]
    steps, jumps = bridge_jumps(dt, apart)
    assert jumps == ((6, 5.0, 950.0, 77.5),)
    np.testing.assert_array_equal(np.delete(steps, 6), np.delete(apart, 6))
    assert steps[6] == 77.5
    spread = np.r_[np.full(500, 0.15), np.full(490, 950.0 / 490), np.full(500, 0.16)]
    _, jumps = bridge_jumps(np.full(spread.size, 0.01), spread)
    assert len(jumps) == 1 and jumps[0][:3] == (500, pytest.approx(4.9), pytest.approx(950.0))
    assert jumps[0][3] == pytest.approx(4.9 * 15.5)
    calm = np.full(10, 30.0)
    steps, jumps = bridge_jumps(np.ones(10), calm)
    assert jumps == () and np.array_equal(steps, calm)
