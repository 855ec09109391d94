"""Tests of roadest.sections on synthetic geometry whose answer is known in closed form.

The network, in local metres east/north of a point near Gyor: section A straight east from
(0, 0) to (500, 0); section B an L from (600, 0) east to (800, 0) then north to (800, 300)
(500 m); C parallel to A 30 m north; D a street crossing A at x = 250. A drive along y = 0
then up x = 800 (1100 m) has A over its drive distance 0 to 500 m (chainage = distance) and
B over 600 to 1100 m (chainage = distance - 600), never C (30 m off) nor D (crossing).
"""

import json
import math

import numpy as np
import pytest

from roadest import iri, recording, sections

LAT0, LON0 = 47.69, 17.63


def to_latlon(x, y):
    """Inverse of the equirectangular projection with WGS84's radii at LAT0 (closed form)."""
    e2 = recording.WGS84_F * (2 - recording.WGS84_F)
    w = math.sqrt(1 - e2 * math.sin(math.radians(LAT0)) ** 2)
    m, n = recording.WGS84_A * (1 - e2) / w**3, recording.WGS84_A / w
    return LAT0 + np.degrees(np.asarray(y) / m), LON0 + np.degrees(
        np.asarray(x) / (n * math.cos(math.radians(LAT0)))
    )


NETWORK = {
    "A": [(0, 0), (500, 0)],
    "B": [(600, 0), (800, 0), (800, 300)],
    "C": [(0, 30), (500, 30)],
    "D": [(250, -200), (250, 200)],
}


def write_network(path):
    feats = []
    for sid, pts in NETWORK.items():
        lat, lon = to_latlon(*np.array(pts, float).T)
        feats.append(
            {
                "type": "Feature",
                "properties": {"id": sid},
                "geometry": {"type": "LineString", "coordinates": np.c_[lon, lat].tolist()},
            }
        )
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return sections.read_sections(path)


def drive_path(step=1.0):
    """Points every ``step`` m along the drive: (x, y, distance)."""
    d = np.arange(0.0, 1100.0 + 1e-9, step)
    x = np.where(d <= 800, d, 800.0)
    y = np.where(d <= 800, 0.0, d - 800.0)
    return x, y, d


@pytest.fixture()
def network(tmp_path):
    return write_network(tmp_path / "net.geojson")


def noisy(x, y, rng, sigma=3.0, wild=(350, 420, 430, 1000)):
    x = x + rng.normal(0, sigma, x.size)
    y = y + rng.normal(0, sigma, y.size)
    for i in wild:  # wild fixes, 150 m off
        y[i] -= 150.0
    return x, y


def test_lengths_follow_the_closed_form(network):
    lengths = {s.id: sections.section_length(s) for s in network}
    # the projection's inverse and WGS84's local distance agree (measured 1.4e-7)
    assert lengths["A"] == pytest.approx(500.0, rel=1e-5)
    assert lengths["B"] == pytest.approx(500.0, rel=1e-5)


def test_drive_matched_with_noise_and_wild_fixes(network):
    x, y, d = drive_path()
    x, y = noisy(x, y, np.random.default_rng(1))
    lat, lon = to_latlon(x, y)
    m = sections.match_drive(lat, lon, None, d, network)
    assert m.intervals["C"] == [] and m.intervals["D"] == []
    (a,) = m.intervals["A"]
    (b,) = m.intervals["B"]
    # ends within 15 m (the tolerance) of the closed form; chainage = distance (measured 3 m)
    assert a.direction == 1 and abs(a.start_m) <= 15 and abs(a.end_m - 500) <= 15
    assert abs(a.chainage_start_m - a.start_m) < 10 and abs(a.chainage_end_m - a.end_m) < 10
    assert b.direction == 1 and abs(b.start_m - 600) <= 15 and abs(b.end_m - 1100) <= 15
    assert abs(b.chainage_end_m - (b.end_m - 600)) < 10


def test_opposite_direction_and_parallel_road(network):
    x, y, d = drive_path()
    x, y = noisy(x[::-1], y[::-1], np.random.default_rng(2), wild=())
    lat, lon = to_latlon(x, y)
    m = sections.match_drive(lat, lon, None, d, network)
    (a,) = m.intervals["A"]
    assert a.direction == -1 and a.chainage_start_m > a.chainage_end_m
    assert abs(a.start_m - 600) <= 15 and abs(a.chainage_start_m - 500) <= 15
    # a drive 30 m north of A, along C: matched to C, not A
    xs = np.arange(0.0, 500.0, 1.0)
    lat, lon = to_latlon(xs, np.full(xs.size, 30.0))
    m = sections.match_drive(lat, lon, np.full(xs.size, 90.0), xs, network)
    assert m.intervals["A"] == [] and len(m.intervals["C"]) == 1


def test_section_records_iri_and_coverage(network):
    dx = 0.05
    grid = np.arange(0.0, 1100.0 + 1e-9, dx)
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(0, 2e-5, grid.size))
    y = np.where(grid >= 560, 3 * (y - y[np.searchsorted(grid, 560)]), y)  # B three times rougher
    x, yy, d = drive_path()
    lat, lon = to_latlon(*noisy(x, yy, rng, wild=()))
    m = sections.match_drive(lat, lon, None, d, network)
    rec = {r["id"]: r for r in sections.section_records(grid, y, m, network)}
    ref_a = iri.iri(y[(grid >= 0) & (grid <= 500)], dx)
    ref_b = iri.iri(y[(grid >= 600) & (grid <= 1100)], dx)
    # the matched ends are within 15 m of the closed form: measured 8e-4 and 3e-4 off
    assert rec["A"]["iri_m_per_km"] == pytest.approx(ref_a, rel=0.05)
    assert rec["B"]["iri_m_per_km"] == pytest.approx(ref_b, rel=0.05)
    assert not rec["A"]["flag"] and rec["C"]["flag_reason"] == "not driven"
    assert rec["A"]["iso_class"] is not None
    # a drive over the first 200 m of A only
    keep = d <= 200
    m = sections.match_drive(lat[keep], lon[keep], None, d[keep], network)
    rec = {r["id"]: r for r in sections.section_records(grid, y, m, network)}
    pct = float(rec["A"]["flag_reason"].split()[1])
    # 200 of 500 m; the matched run ends a few metres short at the drive's end (measured 39 %)
    assert (
        rec["A"]["flag"]
        and rec["A"]["flag_reason"].endswith("% of the section")
        and 36 <= pct <= 41
    )


def test_compare_reports_closed_form():
    base = [1.0, 2.0, 3.0, 4.0]
    reports = [
        [{"id": f"s{i}", "iri_m_per_km": v * k} for i, v in enumerate(base)] for k in (1.0, 1.1)
    ]
    out = sections.compare_reports(reports)
    # |a - 1.1 a| / (1.05 a) = 0.1 / 1.05 for every section
    assert out["mad_pct"] == pytest.approx(100 * 0.1 / 1.05)
    assert out["sections"][("s2", None)]["mean"] == pytest.approx(3.15)
    assert out["correlation"][(0, 1)] == pytest.approx(1.0)
    assert out["opposite"] == {} and out["opposite_mad_pct"] is None
    with pytest.raises(ValueError, match="at least two"):
        sections.compare_reports(reports[:1])


def test_compare_reports_keeps_directions_apart():
    """Drive 0 passes s0 both ways (2 and 4 m/km), drive 1 once each way (2.2 and 3.6)."""
    reports = [
        [
            {"id": "s0", "direction": 1, "iri_m_per_km": 2.0},
            {"id": "s0", "direction": -1, "iri_m_per_km": 4.0},
        ],
        [
            {"id": "s0", "direction": 1, "iri_m_per_km": 2.2},
            {"id": "s0", "direction": -1, "iri_m_per_km": 3.6},
        ],
    ]
    out = sections.compare_reports(reports)
    # same direction: |2 - 2.2| / 2.1 and |4 - 3.6| / 3.8
    assert out["sections"][("s0", 1)]["mad_pct"] == pytest.approx(100 * 0.2 / 2.1)
    assert out["sections"][("s0", -1)]["mad_pct"] == pytest.approx(100 * 0.4 / 3.8)
    # opposite: the four pairs (2, 4), (2, 3.6), (2.2, 4), (2.2, 3.6) over the mean 2.95
    opp = out["opposite"]["s0"]
    assert opp["n"] == 4
    assert opp["mad_pct"] == pytest.approx(100 * (2.0 + 1.6 + 1.8 + 1.4) / 4 / 2.95)


@pytest.mark.parametrize(
    "doc,words",
    [
        ({"type": "Feature", "properties": {}, "geometry": None}, "need an 'id'"),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {},
                        "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]},
                    }
                ],
            },
            "need an 'id'",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"id": 1},
                        "geometry": {"type": "Point", "coordinates": [0, 0]},
                    }
                ],
            },
            "not a LineString",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"id": 1},
                        "geometry": {"type": "LineString", "coordinates": [[0, 0], [0, 0]]},
                    }
                ],
            },
            "two distinct positions",
        ),
        ({"type": "FeatureCollection", "features": []}, "no features"),
    ],
)
def test_read_sections_errors(tmp_path, doc, words):
    p = tmp_path / "s.geojson"
    p.write_text(json.dumps(doc))
    with pytest.raises(sections.SectionError, match=words):
        sections.read_sections(p)


def test_network_as_geopackage_and_bad_ids(tmp_path):
    """GeoPackage in, the same sections out; a missing id among others and a repeated id named."""
    import geopandas as gpd
    import shapely

    from roadest import geo

    net = write_network(tmp_path / "net.geojson")
    frame = gpd.GeoDataFrame(
        {"id": [s.id for s in net]},
        geometry=[shapely.LineString(np.c_[s.lon, s.lat]) for s in net],
        crs=geo.WGS84,
    )
    geo.write_network(frame, tmp_path / "net.gpkg")
    back = sections.read_sections(tmp_path / "net.gpkg")
    assert [s.id for s in back] == [s.id for s in net]
    assert sections.section_length(back[1]) == pytest.approx(500.0, rel=1e-5)
    frame.loc[2, "id"] = None
    geo.write_network(frame, tmp_path / "gap.gpkg")
    with pytest.raises(sections.SectionError, match="feature 2 has no 'id'"):
        sections.read_sections(tmp_path / "gap.gpkg")
    frame.loc[2, "id"] = "A"
    geo.write_network(frame, tmp_path / "dup.gpkg")
    with pytest.raises(sections.SectionError, match="'A' is used twice"):
        sections.read_sections(tmp_path / "dup.gpkg")
    with pytest.raises(sections.SectionError, match="does not exist"):
        sections.read_sections(tmp_path / "none.gpkg")
