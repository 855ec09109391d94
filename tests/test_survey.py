"""Tests of roadest.survey and roadest.geo on synthetic geometry with closed-form answers.

The network of the synthetic tests is laid in a local azimuthal equidistant projection around
a point near Gyor; positions go to WGS84 through pyproj's inverse projection, distances come
back as geodesics, so lengths are checked against the planar closed form.
"""

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from roadest import artifact_files, geo, sections
from roadest.survey import aggregate, config, network, stages
from roadest.survey import estimate as sv_estimate

LAT0, LON0 = 47.69, 17.63
CRS = geo.local_crs([LAT0], [LON0])


def latlon(x, y):
    return geo.to_wgs84(np.asarray(x, float), np.asarray(y, float), CRS)


# ----------------------------------------------------------------------------- geo


def test_local_projection_keeps_distances():
    """1 km east and 1 km north of the centre: the geodesic is 1 km (aeqd is exact from the
    centre; measured 2e-10 relative); 2 km apart off-centre within 1e-6 (measured 3e-8)."""
    lat, lon = latlon([1000.0, 0.0, 3000.0], [0.0, 1000.0, 3000.0])
    d = geo.wgs84_distance(LAT0, LON0, lat, lon)
    assert d[:2] == pytest.approx([1000.0, 1000.0], rel=1e-8)
    lat2, lon2 = latlon([3000.0], [5000.0])
    assert geo.wgs84_distance(lat[2], lon[2], lat2[0], lon2[0]) == pytest.approx(2000.0, rel=1e-6)
    assert geo.bearing(LAT0, LON0, lat[0], lon[0]) == pytest.approx(90.0, abs=1e-3)


def test_locate_chainage_and_beyond_the_ends():
    import shapely

    line = shapely.LineString([(0, 0), (100, 0), (100, 50)])
    d, chain, u = geo.locate(
        line, np.array([30.0, 103.0, -5.0, 120.0]), np.array([4.0, 20.0, 0.0, 60.0])
    )
    assert d[0] == pytest.approx(4.0) and chain[0] == pytest.approx(30.0)
    assert d[1] == pytest.approx(3.0) and chain[1] == pytest.approx(120.0)
    assert u[1] == pytest.approx([0.0, 1.0])
    assert math.isinf(d[2]) and math.isinf(d[3])  # before the start, past the end


# ----------------------------------------------------------------------------- config


def _gain(path):
    path.write_text("kind: iri_gain\niri_gain: 1.1\nspeed_range_m_s: [5, 25]\nestimator: wiener\n")
    return path


def test_config_schema_names_every_problem(tmp_path):
    with pytest.raises(config.SurveyError) as err:
        config.load({"drives": [{"paht": "x"}], "section_m": -1}, tmp_path)
    msg = str(err.value)
    assert "drives/0" in msg and "'path' is a required property" in msg
    assert "section_m" in msg and "less than or equal to the minimum of 0" in msg


def test_config_bad_inputs_named_before_any_job(tmp_path):
    (tmp_path / "bad.csv").write_text("not,a,recording\n1,2\n")
    (tmp_path / "net.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"id": "p"}, "geometry": {"type": "Point", "coordinates": [17.6, 47.7]}}
    ]}))  # fmt: skip
    cfg = {
        "drives": [
            {"path": "bad.csv", "car": "a"},
            {"path": "missing/*.zip", "car": "a"},
            {"path": "bad.csv", "car": "nobody"},
        ],
        "cars": {"a": {"calibration": "a.yaml"}},
        "network": "net.geojson",
    }
    with pytest.raises(config.SurveyError) as err:
        config.load(cfg, tmp_path)
    msg = str(err.value)
    assert "cars/a/calibration: a.yaml does not exist" in msg
    assert "drives/1: missing/*.zip matches no file or folder" in msg
    assert "car 'nobody' is not among cars (a)" in msg
    cfg["cars"]["a"]["calibration"] = str(_gain(tmp_path / "a.yaml"))
    cfg["drives"] = cfg["drives"][:1]
    with pytest.raises(config.SurveyError) as err:
        config.load(cfg, tmp_path)
    msg = str(err.value)
    assert "drive bad (" in msg  # the unreadable drive, named
    assert "feature 'p' is a Point, not a LineString" in msg


# ----------------------------------------------------------------------------- interval


def test_interval_pools_the_passes_with_the_error_model():
    v = np.array([2.0, 2.6, 3.1, 2.2])
    m, lo, hi = aggregate.interval(v)
    nu0, sd0 = aggregate.PRIOR_DF, aggregate.PASS_REL_SD * 2.475
    s = math.sqrt((3 * np.var(v, ddof=1) + nu0 * sd0**2) / (3 + nu0))
    half = stats.t.ppf(0.975, 3 + nu0) * s / 2
    assert (
        m == pytest.approx(2.475)
        and hi - m == pytest.approx(half)
        and m - lo == pytest.approx(half)
    )
    m, lo, hi = aggregate.interval(np.array([4.0]))  # one pass: the model alone
    assert hi - m == pytest.approx(stats.t.ppf(0.975, nu0) * aggregate.PASS_REL_SD * 4.0)


def test_pass_floor_pools_the_records_scatter_with_the_prior():
    groups = [np.array([2.0, 2.2]), np.array([4.0, 3.0, 3.5]), np.array([5.0])]
    r, df = aggregate.pass_floor(groups)
    num = aggregate.PRIOR_DF * aggregate.PASS_REL_SD**2
    num += np.var([2.0, 2.2], ddof=1) / 2.1**2 + 2 * np.var([4.0, 3.0, 3.5], ddof=1) / 3.5**2
    assert df == aggregate.PRIOR_DF + 3 and r == pytest.approx(math.sqrt(num / df))
    assert aggregate.pass_floor([np.array([5.0])]) == (aggregate.PASS_REL_SD, aggregate.PRIOR_DF)


@pytest.mark.parametrize(
    "sd,fixed_low,fixed_high", [(0.04, 0.995, 1.0), (0.08, 0.965, 0.99), (0.16, 0.90, 0.93)]
)
def test_interval_coverage_on_simulated_passes(sd, fixed_low, fixed_high):
    """Coverage of the nominal 95 % interval over 4000 sections of 2 to 6 unbiased passes with
    normal errors of ``sd`` (relative). With the fixed 8 % model (measured): 99.9 % at 4 %,
    97.8 % at 8 %, 91.5 % at 16 %; with the floor from the survey's own passes
    (:func:`pass_floor`): 97.5 to 97.8 % at every sd (the 2 degrees of freedom the floor
    weighs widen the t quantile)."""
    rng = np.random.default_rng(7)
    groups = [3.0 * (1 + sd * rng.standard_normal(rng.integers(2, 7))) for _ in range(4000)]
    floor, _ = aggregate.pass_floor(groups)
    assert floor == pytest.approx(sd, rel=0.03)
    for rel_sd, low, high in (
        (aggregate.PASS_REL_SD, fixed_low, fixed_high),
        (floor, 0.965, 0.985),
    ):
        hits = [
            lo <= 3.0 <= hi for _, lo, hi in (aggregate.interval(v, rel_sd=rel_sd) for v in groups)
        ]
        assert low <= np.mean(hits) <= high


# ----------------------------------------------------------------------------- network, matching


def _track(xs, ys, step=0.05):
    """A profile frame along a planar polyline: distance, a rough elevation, positions."""
    import shapely

    line = shapely.LineString(np.column_stack([xs, ys]))
    d = np.arange(0.0, line.length, step)
    pts = shapely.get_coordinates(shapely.line_interpolate_point(line, d))
    lat, lon = latlon(pts[:, 0], pts[:, 1])
    return pd.DataFrame({"distance_m": d, "lat": lat, "lon": lon, "stretch": 0})


def test_network_from_an_out_and_back_track_is_one_road():
    """Out 1 km east, back 6 m to the side (the other lane): one road of 10 sections, and a
    branch 300 m north from x = 500 a second road starting at the lane tolerance."""
    out_back = _track([0, 1000, 1000, 0], [0, 0, 6, 6])
    branch = _track([0, 500, 500], [-3, -3, 300])
    net = network.network_from_tracks({"a": out_back, "b": branch}, 100.0, 15.0)
    roads = net.groupby("road")["length_m"].sum()
    assert len(roads) == 2
    # 1 km and the 6 m turn; the turn leaves a hook shorter than the tolerance (measured 11 m)
    assert 1006 <= roads.iloc[0] <= 1006 + 15
    # the branch begins where it leaves the first road's 15 m tolerance (y = 15)
    assert roads.iloc[1] == pytest.approx(300 - 15, abs=2)
    first = net[net["road"] == 0]
    assert len(first) == 10 and first["length_m"].std() < 1e-6


def test_passes_per_direction_and_the_network_table(tmp_path):
    """A section driven east twice (drives a, b) and west once (c), each pass with its own
    roughness: the +1 record averages a and b only, the -1 record is c's."""
    import geopandas as gpd
    import shapely

    lat, lon = latlon([0.0, 400.0], [0.0, 0.0])
    net = gpd.GeoDataFrame(
        {"id": ["s"]}, geometry=[shapely.LineString(np.c_[lon, lat])], crs=geo.WGS84
    )
    geo.write_network(net, tmp_path / "net.gpkg")
    secs = sections.read_sections(tmp_path / "net.gpkg")
    rng = np.random.default_rng(3)
    matches, drives, iris = {}, {}, {}
    for did, (x0, x1), scale in (
        ("a", (-50, 450), 1.0),
        ("b", (-50, 450), 1.3),
        ("c", (450, -50), 2.0),
    ):
        fr = _track([x0, x1], [2.0, 2.0])
        fr["elevation_m"] = scale * np.cumsum(rng.normal(0, 2e-5, len(fr)))
        fr["time_s"] = fr["distance_m"] / 15.0
        fr["flagged"] = False
        meta = {"dx_m": 0.05, "confined": [None]}
        m = sv_estimate.read(_written(tmp_path, fr, meta, did), stages.PROFILE)[0]
        matches[did] = __import__("roadest.survey.match", fromlist=["x"]).match_passes(
            m, meta, secs, 15.0
        )
        drives[did] = {"car": "x", "calibrated": did != "c"}
        (row,) = matches[did].itertuples()
        iris[did] = row.iri_m_per_km
        assert row.direction == (1 if did != "c" else -1)
        assert row.coverage > 0.9
    table = aggregate.network_table(net, matches, drives).set_index("direction")
    assert table.loc[1, "passes"] == 2 and table.loc[1, "drive_ids"] == "a,b"
    assert table.loc[1, "iri_m_per_km"] == pytest.approx((iris["a"] + iris["b"]) / 2)
    assert table.loc[-1, "iri_m_per_km"] == pytest.approx(iris["c"])
    assert table.loc[1, "calibrated"] and not table.loc[-1, "calibrated"]
    assert (
        "uncalibrated" in table.loc[-1, "flag_reason"]
        and "one pass" in table.loc[-1, "flag_reason"]
    )
    spreads = aggregate.direction_spreads(table.reset_index())
    assert spreads["same_direction_records"] == 1 and spreads["opposite_sections"] == 1


def _written(tmp_path, frame, meta, did):
    path = tmp_path / f"{did}.parquet"
    sv_estimate.write(frame, str(path), stages.PROFILE, did, meta)
    return str(path)


def test_a_drive_touching_no_section_is_reported_not_fatal(tmp_path):
    import geopandas as gpd
    import shapely

    lat, lon = latlon([0.0, 400.0], [0.0, 0.0])
    net = gpd.GeoDataFrame(
        {"id": ["s"]}, geometry=[shapely.LineString(np.c_[lon, lat])], crs=geo.WGS84
    )
    geo.write_network(net, tmp_path / "net.gpkg")
    empty = pd.DataFrame({c: pd.Series(dtype=float) for c in ("start_m", "end_m", "chainage_from_m",
                          "chainage_to_m", "coverage", "iri_m_per_km", "gd_n0")})  # fmt: skip
    empty.insert(0, "id", pd.Series(dtype=str))
    empty.insert(1, "direction", pd.Series(dtype=int))
    artifact_files.write_artifact(empty, str(tmp_path / "m.parquet"),
                      {"stage": stages.MATCHES, "drive": "far", "car": "x", "calibrated": False})  # fmt: skip
    summary = stages.network_table(
        str(tmp_path / "net.gpkg"), [str(tmp_path / "m.parquet")], str(tmp_path / "sections")
    )
    assert summary["drives_touching_no_section"] == ["far"]
    table = pd.read_csv(tmp_path / "sections.csv")
    assert (table["flag_reason"] == "not driven in this direction").all()
    for suffix in ("csv", "geojson", "gpkg", "html", "png"):
        assert (tmp_path / f"sections.{suffix}").stat().st_size > 0


@pytest.mark.slow
def test_benchmark_tiny_survey_recovers_the_true_iri():
    """benchmarks/survey.py --size tiny (1.5 km of road, 8 drives of about 1 km by the four
    cars, speed varying; ORACLE: the true road): calibrated, the section IRI within 5 % of the
    truth on average in each direction and every car's passes within 5 % (measured -0.8 %,
    -1.2 / -0.4 % per direction, cars -3.9 to +0.9 %); uncalibrated, cars b and c off by their
    own bias (measured -17 % and +40 %)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "survey.py"
    spec = importlib.util.spec_from_file_location("survey_bench", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    out = bench.main(["--size", "tiny", "--seed", "1", "--jobs", "1"])
    cal, unc = out["results"]["calibrated"], out["results"]["uncalibrated"]
    assert cal["records"] >= 20
    assert all(abs(v) < 5.0 for v in cal["per_direction_mean_error_pct"].values())
    cars = cal["interval_check"]["pass_error_by_car_pct"]
    assert set(cars) == set("abcd") and all(abs(m) < 5.0 for m, _ in cars.values())
    assert cal["interval_coverage"] >= 0.8
    cars = unc["interval_check"]["pass_error_by_car_pct"]
    assert cars["b"][0] < -10.0 and cars["c"][0] > 20.0
