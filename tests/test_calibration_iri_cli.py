"""``roadest calibrate --reference-iri`` on sections as agencies hold them (GeoJSON, GeoPackage,
a CSV of positions, the distance table), matched to the drives by GPS, and the survey reading
the calibration it writes.

The drives are experiments/calibration_iri.py's SUV at 12 and 18 m/s over 1 km of 100 m
sections, written as logger exports on a straight road running east, with positions."""

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import experiment
from roadest import calibration as cal
from roadest import cli, geo, reference_iri
from roadest.survey import estimate as survey_estimate

E = experiment("calibration_iri")
LAT0, LON0, M_PER_DEG_LAT = 47.68, 17.63, 111_200.0

pytestmark = pytest.mark.heavy  # the fixture simulates two 1 km drives


def _lon(x):
    """Longitude of the point ``x`` m east of (LAT0, LON0) on the road."""
    return LON0 + np.asarray(x, dtype=float) / (M_PER_DEG_LAT * np.cos(np.radians(LAT0)))


def main_out(capsys, argv):
    status = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


def _features(ref, props=None):
    road = np.array(E.CAL_SECTIONS) + E.CAL_X0  # m on the road
    return [
        {
            "type": "Feature",
            "properties": {"id": f"s{i}", "iri_m_per_km": float(r), **(props or {})},
            "geometry": {
                "type": "LineString",
                "coordinates": [[float(_lon(s0)), LAT0], [float(_lon(s1)), LAT0]],
            },
        }  # fmt: skip
        for i, ((s0, s1), r) in enumerate(zip(road, ref))
    ]


def _geojson(path, features):
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("iri")
    _, drives, ref = E.calibration_drives(E.CARS["suv"], seed=0)
    recs = []
    for a, dt, v in drives:
        t = np.arange(a.size) * dt
        lon = _lon(E.CAL_X0 + v * t)
        path = tmp / f"cal{v:g}.csv"
        pd.DataFrame({"time": t, "a1": a, "speed": v, "lat": LAT0, "lon": lon}).to_csv(
            path, index=False
        )
        recs.append(path)
    road = np.array(E.CAL_SECTIONS) + E.CAL_X0
    pd.DataFrame({"id": [f"s{i}" for i in range(len(ref))], "lat_start": LAT0,
                  "lon_start": _lon(road[:, 0]), "lat_end": LAT0, "lon_end": _lon(road[:, 1]),
                  "iri_m_per_km": ref}).to_csv(tmp / "positions.csv", index=False)  # fmt: skip
    sec = np.array(E.CAL_SECTIONS)
    pd.DataFrame({"start_m": sec[:, 0], "end_m": sec[:, 1], "iri_m_per_km": ref}).to_csv(
        tmp / "distances.csv", index=False
    )
    _geojson(tmp / "sections.geojson", _features(ref, {"direction": 1}))
    frame = geo.read_network(tmp / "sections.geojson")
    geo.write_network(frame, tmp / "sections.gpkg")
    return tmp, recs, ref


def test_calibrate_on_geojson_sections_and_survey_with_it(files, capsys):
    tmp, recs, ref = files
    out = tmp / "suv.yaml"
    status, text, err = main_out(
        capsys, ["calibrate", *recs, "--reference-iri", tmp / "sections.geojson", "--out", out]
    )
    assert status == 0, err
    print(text)
    assert "20 section pass(es)" in text and "fitted: gain = " in text
    assert "speed_exponent" in text and "held at the prior car" in text
    assert "10 pass(es) over the sections" in err
    c = survey_estimate.read_calibration(str(out))  # the survey's reader
    assert isinstance(c, cal.Calibration) and c.source == "section_iri"
    assert c.iri_speed_exponent != 0.0 and c.speeds == pytest.approx((12.0, 18.0))
    # the survey's estimate of one drive with it, against the sections' reference IRI
    frame, meta = survey_estimate.estimate_profile(str(recs[1]), str(out))
    assert meta["calibrated"] is True
    x, y = frame["distance_m"].to_numpy(), frame["elevation_m"].to_numpy()
    got = cal.section_iri(x, y, E.CAL_SECTIONS[1:-1])
    err_pct = 100 * np.abs(got / ref[1:-1] - 1)
    print(f"survey on the calibration drive: {np.round(err_pct, 1)} %")
    assert err_pct.mean() < 8.0  # measured 3.6 % (the fit's residual over both drives)
    status, text, _ = main_out(capsys, ["estimate", recs[0], "--calibration", out])
    assert status == 0 and "calibrated on section IRIs" in text


def test_the_forms_give_the_same_passes(files):
    # GeoJSON, GeoPackage and a CSV of positions matched by GPS give the distance table's
    # sections to within the matching's step (0.5 m).
    tmp, recs, ref = files
    df = pd.read_csv(recs[0])
    dist = 12.0 * df["time"].to_numpy()
    table, _ = reference_iri.passes(reference_iri.read_reference(str(tmp / "distances.csv")), dist)
    for name in ("sections.geojson", "sections.gpkg", "positions.csv"):
        r = reference_iri.read_reference(str(tmp / name))
        got, ids = reference_iri.passes(r, dist, df["lat"], df["lon"])
        assert ids == [f"s{i}" for i in range(10)], name
        np.testing.assert_allclose(got[:, 2], table[:, 2], rtol=1e-12)
        assert np.max(np.abs(got[:, :2] - table[:, :2])) <= 0.6, name  # measured 0.5 m


def test_the_fit_holds_what_the_car_file_gives(files, capsys, tmp_path):
    tmp, recs, _ = files
    car = tmp_path / "car.yaml"
    car.write_text("m_body: 900\na: 1.3\nb: 1.5\nx_phone: -0.3\n")
    out = tmp_path / "cal.yaml"
    argv = ["calibrate", *recs, "--reference-iri", tmp / "positions.csv", "--car", car,
            "--iri-model", "speed", "--out", out, "--json"]  # fmt: skip
    status, text, err = main_out(capsys, argv)
    assert status == 0, err
    doc = json.loads(text)
    assert doc["parameters"]["b"] == 1.5  # the calibrated car's fields, as for a profile
    held = {
        p["name"]: p["value"] for p in doc["fit"]["parameters"] if p["status"] == "held (given)"
    }
    assert held == {"m_body": 900.0, "a": 1.3, "b": 1.5, "x_phone": -0.3}
    c = cal.Calibration.from_yaml(str(out))
    assert (c.car.m_body, c.car.a, c.car.b, c.car.x_phone) == (900.0, 1.3, 1.5, -0.3)


def _fails(capsys, argv, *needles):
    status, _, err = main_out(capsys, argv)
    assert status != 0
    for n in needles:
        assert n in err, err
    return err


def test_bad_reference_files_are_named(files, capsys, tmp_path):
    tmp, recs, ref = files
    out = tmp_path / "x.yaml"
    run = ["calibrate", *recs, "--out", out, "--reference-iri"]
    no_iri = _geojson(tmp_path / "a.geojson", _features(ref))
    _fails(capsys, run + [no_iri, "--iri-property", "iri"], "no 'iri' property",
           "iri_m_per_km", "--iri-property")  # fmt: skip
    far = _features(ref)
    for f in far:  # the same sections 2 km north
        f["geometry"]["coordinates"] = [[x, y + 2000 / M_PER_DEG_LAT] for x, y in f["geometry"]["coordinates"]]  # fmt: skip
    _fails(capsys, run + [_geojson(tmp_path / "far.geojson", far)], "no section of", "matched")
    against = _geojson(tmp_path / "back.geojson", _features(ref, {"direction": -1}))
    _fails(capsys, run + [against], "no section of", "in its direction")
    bad_dir = _geojson(tmp_path / "dir.geojson", _features(ref, {"direction": "north"}))
    _fails(capsys, run + [bad_dir], "'north'", "must be 1")
    neg = _features(ref)
    neg[3]["properties"]["iri_m_per_km"] = -1.0
    _fails(capsys, run + [_geojson(tmp_path / "neg.geojson", neg)], "'s3'", "number > 0")
    cols = tmp_path / "cols.csv"
    pd.DataFrame({"from": [0.0], "to": [100.0], "iri_m_per_km": [2.0]}).to_csv(cols, index=False)
    _fails(capsys, run + [cols], "start_m, end_m", "lat_start")
    beyond = tmp_path / "beyond.csv"
    pd.DataFrame({"start_m": [5000.0], "end_m": [5100.0], "iri_m_per_km": [2.0]}).to_csv(
        beyond, index=False
    )
    _fails(capsys, run + [beyond], "no section of", "beyond every recording")
    nopos = tmp_path / "nopos.csv"
    pd.read_csv(recs[0]).drop(columns=["lat", "lon"]).to_csv(nopos, index=False)
    argv = ["calibrate", nopos, "--out", out, "--reference-iri", tmp / "sections.geojson"]
    _fails(capsys, argv, "by position", "has none")
    _fails(capsys, run + [tmp_path / "missing.geojson"], "does not exist")
    yaml_ref = tmp_path / "ref.yaml"
    yaml_ref.write_text(yaml.safe_dump({"a": 1}))
    _fails(capsys, run + [yaml_ref], "must end in .csv")


def test_the_gain_model_writes_an_iri_gain_the_survey_reads(files, capsys, tmp_path):
    """``--iri-model gain``: one gain on the nominal quarter-car's estimate (the survey
    benchmark's quarter-cars are calibrated so, tests/test_survey.py), least squares through
    the origin of the sections' IRIs; ``--car`` (a half-car) does not go with it."""
    import yaml

    _, recs, _ = files
    out = tmp_path / "gain.yaml"
    argv = ["calibrate", *recs, "--reference-iri", files[0] / "distances.csv"]
    status, text, err = main_out(capsys, [*argv, "--iri-model", "gain", "--out", out])
    assert status == 0, err
    data = yaml.safe_load(out.read_text())
    assert data["kind"] == "iri_gain" and f"{data['iri_gain']:.4g}" in text
    got = survey_estimate.read_calibration(str(out))
    assert isinstance(got, cal.IriGain) and got.gain == data["iri_gain"]
    _fails(capsys, [*argv, "--iri-model", "gain", "--car", "x.yaml", "--out", out], "--car")
