"""Tests of roadest.profile_files (measured profile files) and of ``roadest iri``.

References: unit conversions by their definitions (1 ft = 0.3048 m, 1 in = 25.4 mm); the
segment IRI against roadest.iri.iri_segments (ASTM E1926, tested against its own references
in tests/test_iri.py); the grade filter against the closed-form gain of a zero-phase
Butterworth high-pass, ``1 / (1 + (fc / n)^(2 N))``. The ERD files are written here in the
layout of the LTPP database's ERD profiles (header keywords in 8-character fields, an END
line, text scans).
"""

import json

import numpy as np
import pandas as pd
import pytest

from roadest import cli, iri, iso8608, profile_files

DX = 0.05


def erd_text(data, dx=0.025, units=("mm", "mm"), names=("Left", "Right"), xunits="m", end="END"):
    nscan, nchan = data.shape
    head = [
        "ERDFILEV2.00",
        f"{nchan:7d},{nscan:7d},     -1,      1,      5,{dx:13.4f},     -1,",
        "TITLE   Test section: Run 1",
        "SHORTNAM" + "".join(f"{n:<8}" for n in names),
        "UNITSNAM" + "".join(f"{u:<8}" for u in units),
        f"XUNITS  {xunits}",
        "DATE    11/Apr/1997",
        "",
    ]
    if end:
        head.append(end)
    body = [" ".join(f"{v:.6f}" for v in row) for row in data]
    return "\n".join(head + body) + "\n"


@pytest.fixture(scope="module")
def road():
    rng = np.random.default_rng(5)
    return iso8608.profile("C", 320.0, DX, rng)


# --------------------------------------------------------------------------- reading


def test_csv_profile_in_metres(tmp_path, road):
    path = tmp_path / "p.csv"
    x = np.arange(road.size) * DX
    pd.DataFrame({"distance_m": x, "elevation_m": road, "other": 1}).to_csv(path, index=False)
    d, e, meta = profile_files.read_profile(path)
    np.testing.assert_allclose(d, x)
    np.testing.assert_allclose(e, road)
    assert meta["format"] == "table" and meta["distance_unit"] == "m"


def test_table_units_are_converted(tmp_path):
    path = tmp_path / "p.parquet"
    x_ft = np.arange(200) * 0.5
    pd.DataFrame({"Distance_ft": x_ft, "elevation_in": np.cos(x_ft)}).to_parquet(path)
    d, e, meta = profile_files.read_profile(path)
    np.testing.assert_allclose(d, x_ft * 0.3048)
    np.testing.assert_allclose(e, np.cos(x_ft) * 0.0254)
    assert (meta["distance_unit"], meta["elevation_unit"]) == ("ft", "in")


def test_erd_profile_channels_and_units(tmp_path):
    rng = np.random.default_rng(1)
    data = rng.normal(size=(800, 2))
    path = tmp_path / "run1.erd"
    path.write_text(erd_text(data, dx=0.1, units=("mm", "in"), xunits="ft"))
    d, e, meta = profile_files.read_profile(path)
    np.testing.assert_allclose(d, np.arange(800) * 0.1 * 0.3048)
    np.testing.assert_allclose(e, data[:, 0] * 1e-3, atol=1e-8)  # written to 1e-6 mm
    assert meta["channel"] == "Left" and meta["channels"] == ["Left", "Right"]
    assert meta["title"] == "Test section: Run 1"
    for channel in (2, "2", "right"):
        _, e2, meta2 = profile_files.read_profile(path, channel)
        np.testing.assert_allclose(e2, data[:, 1] * 0.0254, atol=1e-7)  # to 1e-6 in
        assert meta2["channel"] == "Right"


def test_erd_is_recognised_by_its_first_line(tmp_path):
    data = np.random.default_rng(2).normal(size=(600, 1))
    path = tmp_path / "profile.dat"
    path.write_text(erd_text(data, units=("m",), names=("Center",)))
    _, e, meta = profile_files.read_profile(path)
    assert meta["format"] == "erd"
    np.testing.assert_allclose(e, data[:, 0], atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"units": ("furlong", "mm")}, ("unknown elevation unit", "furlong")),
        ({"xunits": "cubits"}, ("unknown distance unit", "cubits")),
        ({"end": None}, ("no END line",)),
        ({"dx": 0.0}, ("sample interval", "> 0")),
    ],
)
def test_erd_errors(tmp_path, kwargs, words):
    data = np.zeros((600, 2))
    path = tmp_path / "bad.erd"
    path.write_text(erd_text(data, **kwargs))
    with pytest.raises(ValueError) as exc:
        profile_files.read_profile(path)
    for w in words:
        assert w in str(exc.value)


def test_erd_too_few_numbers_and_bad_channel(tmp_path):
    path = tmp_path / "short.erd"
    text = erd_text(np.zeros((600, 2)))
    path.write_text(text.replace("    600,", "    900,"))
    with pytest.raises(ValueError, match="900 scans of 2 channel"):
        profile_files.read_profile(path)
    path.write_text(text)
    with pytest.raises(ValueError, match="channel must be 1 to 2"):
        profile_files.read_profile(path, 3)
    with pytest.raises(ValueError, match="no channel 'Centre'"):
        profile_files.read_profile(path, "Centre")


def test_binary_erd_is_refused_clearly(tmp_path):
    path = tmp_path / "run.erd"
    text = erd_text(np.zeros((10, 1)), units=("mm",), names=("L",))
    path.write_text(text.split("END")[0] + "END\n")
    (tmp_path / "run.bin").write_bytes(b"\0" * 40)
    with pytest.raises(ValueError, match="binary ERD"):
        profile_files.read_profile(path)


@pytest.mark.parametrize(
    "distance, elevation, words",
    [
        (
            np.r_[np.arange(300), 298, np.arange(301, 400)] * DX,
            None,
            ("strictly increasing", "point 300"),
        ),
        (np.arange(400) * DX, np.r_[np.zeros(100), np.nan, np.zeros(299)], ("NaN", "point 100")),
        (np.arange(200) * DX, None, ("9.95 m", "at least 11.25 m")),
        (np.arange(2) * DX, None, ("2 point(s)",)),
    ],
)
def test_profile_errors(tmp_path, distance, elevation, words):
    path = tmp_path / "p.csv"
    elevation = np.zeros(distance.size) if elevation is None else elevation
    pd.DataFrame({"distance_m": distance, "elevation_m": elevation}).to_csv(path, index=False)
    with pytest.raises(ValueError) as exc:
        profile_files.read_profile(path)
    for w in words:
        assert w in str(exc.value)


def test_table_errors(tmp_path):
    path = tmp_path / "p.csv"
    pd.DataFrame({"distance_yd": np.arange(400.0), "elevation_m": 0.0}).to_csv(path, index=False)
    with pytest.raises(ValueError, match="unknown distance unit 'yd'"):
        profile_files.read_profile(path)
    pd.DataFrame({"x": np.arange(400.0), "elevation_m": 0.0}).to_csv(path, index=False)
    with pytest.raises(ValueError, match="distance_<unit>"):
        profile_files.read_profile(path)
    with pytest.raises(ValueError, match="does not exist"):
        profile_files.read_profile(tmp_path / "none.csv")
    (tmp_path / "p.xlsx").write_text("x")
    with pytest.raises(ValueError, match=r"\.csv, \.parquet or \.erd"):
        profile_files.read_profile(tmp_path / "p.xlsx")


# --------------------------------------------------------------------------- conditioning


def test_spacing_within_the_iri_limit():
    assert profile_files.spacing(np.arange(100) * 0.025) == pytest.approx(0.025)
    assert profile_files.spacing(np.arange(100) * 0.3048) == pytest.approx(0.1524)  # 1 ft -> 6 in
    assert profile_files.spacing(np.arange(100) * 0.3) == pytest.approx(0.3)


def test_resample_is_exact_on_a_line_and_keeps_a_uniform_grid():
    rng = np.random.default_rng(4)
    x = np.sort(rng.uniform(0, 50, 800))
    x[0], x[-1] = 0.0, 50.0
    gx, gy = profile_files.resample(x, 3.0 * x - 1.0, 0.1)
    np.testing.assert_allclose(np.diff(gx), 0.1)
    np.testing.assert_allclose(gy, 3.0 * gx - 1.0, atol=1e-12)
    u = np.arange(300) * 0.05
    hx, hy = profile_files.resample(u, np.sin(u), 0.05)
    np.testing.assert_array_equal(hy, np.sin(u))


@pytest.mark.parametrize("ratio", [0.5, 1.0, 3.0, 10.0])
def test_remove_grade_gain_is_the_zero_phase_butterworth(ratio):
    """A sinusoid at n = ratio * fc keeps the amplitude 1 / (1 + (fc/n)^4) (order 2 run twice),
    with no phase shift; measured away from the ends."""
    dx, fc = 0.05, 0.011
    n = ratio * fc
    x = np.arange(int(4000 / dx)) * dx
    y = np.sin(2 * np.pi * n * x + 0.3)
    z = profile_files.remove_grade(y, dx, fc)
    mid = slice(x.size // 4, 3 * x.size // 4)
    basis = np.column_stack(
        [np.sin(2 * np.pi * n * x[mid] + 0.3), np.cos(2 * np.pi * n * x[mid] + 0.3)]
    )
    (a, b), *_ = np.linalg.lstsq(basis, z[mid], rcond=None)
    assert a == pytest.approx(1 / (1 + ratio**-4), rel=2e-3, abs=2e-4)
    assert abs(b) < 2e-3  # zero phase


def test_remove_grade_removes_a_constant_grade_and_keeps_the_roughness(road):
    x = np.arange(road.size) * DX
    graded = profile_files.remove_grade(road + 0.03 * x - 4.0, DX)  # a 3 % grade, 4 m below
    np.testing.assert_allclose(graded, profile_files.remove_grade(road, DX), atol=1e-9)
    assert np.max(np.abs(profile_files.remove_grade(0.03 * x, DX))) < 1e-9
    assert iri.iri(graded, DX) == pytest.approx(iri.iri(road, DX), rel=0.02)


def test_remove_grade_arguments():
    with pytest.raises(ValueError, match="cutoff_cycles_per_m"):
        profile_files.remove_grade(np.zeros(100), 0.05, 20.0)
    with pytest.raises(ValueError, match="order"):
        profile_files.remove_grade(np.zeros(100), 0.05, order=0)


# --------------------------------------------------------------------------- roadest iri


def test_roadest_iri_csv(tmp_path, capsys, road):
    path = tmp_path / "p.csv"
    pd.DataFrame({"distance_m": 1000.0 + np.arange(road.size) * DX, "elevation_m": road}).to_csv(
        path, index=False
    )
    report, plot = tmp_path / "seg.csv", tmp_path / "p.png"
    argv = ["iri", str(path), "--json", "--report", str(report), "--plot", str(plot)]
    assert cli.main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    edges, values = iri.iri_segments(road, DX, 100.0)
    assert [s["start_m"] for s in res["segments"]] == pytest.approx(list(1000.0 + edges[:-1]))
    assert [s["iri_m_per_km"] for s in res["segments"]] == pytest.approx(list(values), rel=1e-9)
    assert res["iri_m_per_km"] == pytest.approx(float(iri.iri(road, DX)), rel=1e-9)
    assert res["iso_class"] == iso8608.classify(iso8608.fit_gd_n0(road, DX))
    assert res["dx_m"] == pytest.approx(DX)
    seg = pd.read_csv(report)
    assert list(seg["iri_m_per_km"]) == pytest.approx(list(values), rel=1e-8)
    assert plot.stat().st_size > 1000
    # human output
    assert cli.main(["iri", str(path), "--segment", "0.1", "--segment-unit", "mi"]) == 0
    out = capsys.readouterr().out
    assert "per 0.1 mi segment" in out and "ASTM E1926" in out


def test_roadest_iri_erd_channel(tmp_path, capsys, road):
    data = np.column_stack([road, 2 * road]) * 1e3  # mm
    path = tmp_path / "run.erd"
    path.write_text(erd_text(data, dx=DX))
    assert cli.main(["iri", str(path), "--json"]) == 0
    left = json.loads(capsys.readouterr().out)
    assert cli.main(["iri", str(path), "--json", "--channel", "Right"]) == 0
    right = json.loads(capsys.readouterr().out)
    assert right["channel"] == "Right"
    assert right["iri_m_per_km"] == pytest.approx(2 * left["iri_m_per_km"], rel=1e-5)
    assert left["iri_m_per_km"] == pytest.approx(float(iri.iri(road, DX)), rel=1e-5)


def test_roadest_iri_reads_the_profile_estimate_writes(tmp_path, capsys):
    """``roadest estimate --out profile.csv`` then ``roadest iri profile.csv``: the same IRI
    over the same (reported) stretch."""
    rec = tmp_path / "rec.csv"
    assert (
        cli.main(
            [
                "simulate",
                "--class",
                "C",
                "--speed",
                "15",
                "--length",
                "160",
                "--seed",
                "3",
                "--out",
                str(rec),
            ]
        )
        == 0
    )
    prof = tmp_path / "profile.csv"
    assert cli.main(["estimate", str(rec), "--speed", "15", "--out", str(prof), "--json"]) == 0
    capsys.readouterr()
    df = pd.read_csv(prof)
    central = tmp_path / "central.csv"
    df[df["reported"]].to_csv(central, index=False)
    assert cli.main(["estimate", str(rec), "--speed", "15", "--json"]) == 0
    est = json.loads(capsys.readouterr().out)
    assert cli.main(["iri", str(central), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["iri_m_per_km"] == pytest.approx(est["iri_m_per_km"], rel=1e-6)


def test_segment_iri_keeps_uniform_profiles_and_takes_irregular_ones_exactly():
    rng = np.random.default_rng(21)
    x = np.arange(0.0, 150.0 + 1e-9, 0.05)
    y = np.cumsum(rng.normal(0.0, 2e-5, x.size))
    edges, values, method = profile_files.segment_iri(x, y, 50.0)
    ref_edges, ref = iri.iri_segments(y, 0.05, 50.0)
    # the same function on the same points (the median step of the grid is 0.05 to 6e-14)
    assert method == "uniform" and np.allclose(values, ref, rtol=1e-12)
    assert np.allclose(edges, ref_edges, rtol=1e-12)
    keep = np.sort(rng.choice(x.size, 1200, replace=False))
    keep = np.unique(np.r_[0, keep, x.size - 1])
    edges, values, method = profile_files.segment_iri(x[keep], y[keep], 50.0)
    assert (
        method.startswith("exact")
        and profile_files.is_uniform(x)
        and not profile_files.is_uniform(x[keep])
    )
    # the exact method on the irregular points against the uniform method on a 0.01 m grid of
    # the same (linearly interpolated) points
    grid = np.arange(0.0, 150.0 + 1e-9, 0.01)
    _, fine = iri.iri_segments(np.interp(grid, x[keep], y[keep]), 0.01, 50.0)
    assert np.allclose(values, fine, rtol=1e-3)
