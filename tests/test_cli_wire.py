"""The ``roadest`` command wired to the loggers' reader, road network sections, the car prior,
the calibration and the uncalibrated note (roadest.cli: estimate, compare, calibrate).

The drives are simulated with the library (the paper's quarter-car, or a half-car other than
the one the calibration starts from), so the truth is known; the phyphox drives are the real
recordings of tests/data/phyphox-gyor."""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from roadest import cli, drive, halfcar, iri, iso8608, logger_model, noise, vehicle

DATA = Path(__file__).parent / "data" / "phyphox-gyor"
LAT0, LON0 = 47.68, 17.63  # Gyor
M_PER_DEG_LAT = 111_200.0


def main_out(capsys, argv):
    status = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


def quarter_car_drive(road, dx, speed, rate_hz, rng, snr_db=20.0):
    """a1 at ``rate_hz`` of the paper's car over ``road`` at a constant speed, with noise."""
    dt = 1e-3
    resp = vehicle.simulate(vehicle.PAPER_CAR, vehicle.road_to_time(road, dx, speed, dt), dt)
    rec, dt_rec = logger_model.record({"a1": resp.sensors()["a1"]}, dt, rate_hz=rate_hz)
    a1 = noise.add_noise(rec["a1"], snr_db, rng)
    return np.arange(a1.size) * dt_rec, a1


# ----------------------------------------------------------------------------- loggers


def test_phyphox_export_end_to_end(capsys):
    zipped = DATA / "test_00.zip"
    status, out, err = main_out(capsys, ["estimate", zipped, "--estimator", "wiener"])
    assert status == 0, err
    assert f"read {zipped} (phyphox)" in err and "Accelerometer.csv" in err
    assert "vertical: gravity" in err and "speed: GPS speed" in err
    assert "Road estimated by 'wiener'" in out and "UNCALIBRATED" in out
    status, out, err = main_out(capsys, ["estimate", zipped, "--estimator", "wiener", "--json"])
    assert status == 0 and err == ""
    doc = json.loads(out)
    read = doc["recording"]["read"]
    assert read["format"] == "phyphox" and read["acceleration"] == "with gravity"
    assert read["time_unit"] == "s" and read["fixes"]["kept"] > 100
    assert 95 < read["rate_hz"] < 105  # about 99.6 Hz (the data's README)
    assert doc["calibrated"] is False and doc["calibration"] is None
    assert doc["calibration_note"] == drive.UNCALIBRATED_NOTE
    assert doc["segments"] and doc["recording"]["positions"] is True


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """A 150 m a1 drive at 15 m/s, 200 Hz, as a DataFrame (time in s)."""
    rng = np.random.default_rng(5)
    dx = 0.05
    road = iso8608.taper(iso8608.profile("C", 150.0, dx, rng), dx, 5.0)
    t, a1 = quarter_car_drive(road, dx, 15.0, 200.0, rng)
    return pd.DataFrame({"time": t, "a1": a1})


def _json(capsys, argv):
    status, out, err = main_out(capsys, argv + ["--json"])
    assert status == 0, err
    return json.loads(out)


def test_odd_files_read_as_written(tmp_path, capsys, plain):
    base = _json(
        capsys,
        ["estimate", _csv(tmp_path / "a.csv", plain), "--speed", 15, "--estimator", "wiener"],
    )
    semi = tmp_path / "semi.csv"
    semi.write_text(plain.to_csv(index=False, sep=";", decimal=","))
    ms = _csv(tmp_path / "ms.csv", plain.assign(time=plain["time"] * 1e3))
    for path, what in ((semi, ("delimiter", ";")), (ms, ("time_unit", "ms"))):
        doc = _json(capsys, ["estimate", path, "--speed", 15, "--estimator", "wiener"])
        assert doc["recording"]["read"][what[0]] == what[1]
        # the same numbers as the plain file, to the CSV's printed digits
        assert doc["iri_m_per_km"] == pytest.approx(base["iri_m_per_km"], rel=1e-6)
    assert _json(capsys, ["estimate", semi, "--speed", 15, "--estimator", "wiener",
                          "--delimiter", ";", "--decimal", ","])["recording"]["read"]["dialect_how"] == "stated"  # fmt: skip


def _csv(path, df):
    df.to_csv(path, index=False)
    return path


def test_backwards_time_one_line_nothing_written(tmp_path, capsys, plain):
    df = plain.copy()
    df.loc[300, "time"] = df.loc[298, "time"]
    path = _csv(tmp_path / "back.csv", df)
    out = tmp_path / "profile.csv"
    status, stdout, err = main_out(capsys, ["estimate", path, "--speed", 15, "--out", out])
    assert status == 1 and stdout == ""
    lines = [ln for ln in err.splitlines() if ln.startswith("roadest: error:")]
    assert len(lines) == 1 and "backwards at row 300" in lines[0]
    assert not out.exists()


def test_exact_iri_of_an_irregular_profile(tmp_path, capsys):
    rng = np.random.default_rng(8)
    dx = 0.05
    road = iso8608.profile("C", 220.0, dx, rng)
    x = np.sort(np.r_[0.0, rng.uniform(0, 219.0, 4000)])
    y = np.interp(x, np.arange(road.size) * dx, road)
    path = _csv(tmp_path / "irr.csv", pd.DataFrame({"distance_m": x, "elevation_m": y}))
    status, out, err = main_out(capsys, ["iri", path, "--json"])
    doc = json.loads(out)
    assert doc["iri_method"] == "exact piecewise-linear (irregular spacing)"
    edges, values = iri.iri_segments_irregular(x, y, 100.0)
    assert [s["iri_m_per_km"] for s in doc["segments"]] == pytest.approx(list(values), rel=1e-12)
    status, out, err = main_out(capsys, ["iri", path])
    assert status == 0 and "IRI by the exact piecewise-linear" in err


# ----------------------------------------------------------------------------- car prior


def _car_file(tmp_path, **extra):
    car = {"m1": 372.0, "m2": 45.0, "k1": 35000.0, "k2": 190000.0, "c1": 3000.0, **extra}
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(car))
    return path


def test_car_prior_keys_read(tmp_path, capsys, plain, monkeypatch):
    from roadest.estimators import adaptive

    seen = {}
    real = adaptive.prior_from_car_fields

    def spy(fields):
        seen.update(fields)
        return real(fields)

    monkeypatch.setattr(adaptive, "prior_from_car_fields", spy)
    path = _car_file(tmp_path, m1_uncertainty_pct=10, c1_uncertainty_pct=30)
    argv = ["estimate", _csv(tmp_path / "a.csv", plain), "--speed", 15, "--car", path]
    doc = _json(capsys, [*argv, "--estimator", "adaptive"])
    assert seen == {"m1_uncertainty_pct": 10, "c1_uncertainty_pct": 30}
    st = doc["stretches"][0]
    assert {"body_frequency_hz", "damping_ratio"} <= set(st["identified"])
    ident = st["identified"]
    assert ident["body_frequency_hz"] == pytest.approx(
        math.sqrt(ident["k1"] / ident["m1"]) / (2 * math.pi), rel=1e-9
    )
    assert isinstance(st["at_bound"], bool) and isinstance(st["fallback"], str)


@pytest.mark.parametrize("value", [0, -5, "ten", True])
def test_car_prior_refused_when_bad(tmp_path, capsys, plain, value):
    path = _car_file(tmp_path, k1_uncertainty_pct=value)
    status, out, err = main_out(
        capsys, ["estimate", _csv(tmp_path / "a.csv", plain), "--speed", 15, "--car", path]
    )
    assert status == 1 and out == ""
    lines = err.strip().splitlines()
    assert lines == [ln for ln in lines if ln.startswith("roadest: error:")] and len(lines) == 1
    assert "k1_uncertainty_pct" in lines[0] and "> 0" in lines[0]


def test_bound_text_says_what_was_held():
    info = {"at_bound": np.array([True]), "bound": np.array(["m1 low"], dtype=object),
            "fallback": np.array(["m1"], dtype=object)}  # fmt: skip
    text = drive.bound_text(info, vehicle.PAPER_CAR)
    assert (
        text
        == f"search for m1 ended on its lower bound: m1 held at the nominal {vehicle.PAPER_CAR.m1:.4g} kg"
    )
    assert (
        drive.bound_text({"at_bound": False, "bound": "", "fallback": ""}, vehicle.PAPER_CAR)
        is None
    )


# ----------------------------------------------------------------------------- sections


def _north(d):
    """Positions of a drive due north of (LAT0, LON0), ``d`` m along it (a local approximation)."""
    return LAT0 + np.asarray(d) / M_PER_DEG_LAT, np.full(np.size(d), LON0)


def _network(tmp_path):
    feats = []
    for i, (a, b) in enumerate([(30.0, 230.0), (230.0, 430.0), (430.0, 560.0), (2000.0, 2100.0)]):
        lat, lon = _north([a, (a + b) / 2, b])
        coords = [[float(o), float(la)] for o, la in zip(lon + 1e-5, lat)]  # ~0.75 m east
        feats.append({"type": "Feature", "properties": {"id": f"S{i}"},
                      "geometry": {"type": "LineString", "coordinates": coords}})  # fmt: skip
    path = tmp_path / "network.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


@pytest.fixture(scope="module")
def north_road():
    dx = 0.05
    road = iso8608.taper(iso8608.profile("C", 600.0, dx, np.random.default_rng(77)), dx, 5.0)
    return road, dx


def _drive_file(path, road, dx, seed, speed=15.0):
    rng = np.random.default_rng(seed)
    t, a1 = quarter_car_drive(road, dx, speed, 100.0, rng)
    fix = (np.arange(t.size) // 100) * 100  # one fix a second, held between
    lat, lon = _north(speed * t[fix])
    pd.DataFrame({"time": t, "a1": a1, "speed": speed, "lat": lat, "lon": lon}).to_csv(
        path, index=False
    )
    return path


def test_sections_and_compare(tmp_path, capsys, north_road):
    road, dx = north_road
    net = _network(tmp_path)
    docs = []
    for k, seed in enumerate((1, 2)):
        rec = _drive_file(tmp_path / f"d{k}.csv", road, dx, seed)
        report = tmp_path / f"s{k}.geojson"
        status, out, err = main_out(capsys, ["estimate", rec, "--estimator", "wiener", "--sections", net,
                                             "--report", report, "--json"])  # fmt: skip
        assert status == 0, err
        (tmp_path / f"r{k}.json").write_text(out)
        docs.append(json.loads(out))
        gj = json.loads(report.read_text())
        assert [f["properties"]["id"] for f in gj["features"]] == ["S0", "S1", "S2"]
    for doc in docs:
        secs = {s["id"]: s for s in doc["sections"]}
        assert set(secs) == {"S0", "S1", "S2"}  # S3 is 1.4 km away: not driven, not listed
        assert {"id", "covered_m", "iri_m_per_km", "iso_class", "flag", "flag_reason"} <= set(
            secs["S0"]
        )
        # reported 20 to 580 m of the drive: S0 fully (200 m), S2 from 430 to 580 (130 m)
        assert secs["S1"]["covered_m"] == pytest.approx(200.0, abs=2.0)  # measured 0.4 m off
        assert not secs["S1"]["flag"]
        # the section IRI is the estimate's over the same stretch; the truth's within 15 %
        true = iri.iri(road[int(230 / dx) : int(430 / dx)], dx)
        assert secs["S1"]["iri_m_per_km"] == pytest.approx(true, rel=0.15)
    status, out, err = main_out(
        capsys, ["compare", tmp_path / "r0.json", tmp_path / "r1.json", "--json"]
    )
    assert status == 0, err
    cmp = json.loads(out)
    mine = []
    for sid in ("S0", "S1", "S2"):
        a, b = (next(s["iri_m_per_km"] for s in d["sections"] if s["id"] == sid) for d in docs)
        mine.append(100 * abs(a - b) / ((a + b) / 2))
        got = next(s for s in cmp["sections"] if s["id"] == sid)
        assert got["mad_pct"] == pytest.approx(mine[-1], rel=1e-9)
    assert cmp["mad_pct"] == pytest.approx(np.mean(mine), rel=1e-9)
    assert cmp["correlation"][0]["drives"] == [0, 1]
    status, out, err = main_out(capsys, ["compare", tmp_path / "r0.json", tmp_path / "r1.json"])
    assert status == 0 and "mean abs. difference" in out


def test_sections_need_positions(tmp_path, capsys, plain):
    net = _network(tmp_path)
    status, out, err = main_out(capsys, ["estimate", _csv(tmp_path / "a.csv", plain), "--speed", 15,
                                         "--sections", net])  # fmt: skip
    errors = [ln for ln in err.splitlines() if ln.startswith("roadest: error:")]
    assert status == 1 and len(errors) == 1 and "positions" in errors[0]


def test_compare_refuses_a_report_without_sections(tmp_path, capsys, plain):
    doc = _json(
        capsys,
        ["estimate", _csv(tmp_path / "a.csv", plain), "--speed", 15, "--estimator", "wiener"],
    )
    (tmp_path / "a.json").write_text(json.dumps(doc))
    status, out, err = main_out(capsys, ["compare", tmp_path / "a.json", tmp_path / "a.json"])
    assert status == 1 and "has no sections" in err


# ----------------------------------------------------------------------------- calibration

DX = 0.05
HC_DT = 2e-3
# a sedan other than halfcar.SEDAN (the calibration's start): stiffer front, softer rear,
# the phone further back on a stiffer holder (the springs, dampers, phone and holder of
# tests/test_calibration.py's SEDAN_TRUE, on halfcar.SEDAN's body, axles, tyres and wheels)
CAR_TRUE = halfcar.SEDAN.replace(k_front=30e3, c_front=2300.0, k_rear=22e3, c_rear=1500.0,
                                 x_phone=0.7, holder_hz=15.0, holder_zeta=0.15)  # fmt: skip


def _halfcar_file(path, car, prof, x0, speed, length, rng):
    t = np.arange(int(length / speed / HC_DT)) * HC_DT
    res = halfcar.simulate(car, prof, DX, x0 + speed * t, HC_DT)
    rec, dt = logger_model.record({"a1": res.phone}, HC_DT, rate_hz=100.0)
    a1 = rec["a1"] + 0.02 * rng.standard_normal(rec["a1"].size)
    pd.DataFrame({"time": np.arange(a1.size) * dt, "a1": a1, "speed": speed}).to_csv(
        path, index=False
    )
    return path


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cal")
    rng = np.random.default_rng(1)
    prof = iso8608.taper(iso8608.profile("C", 760.0, DX, np.random.default_rng(2024)), DX, 5.0)
    x = np.arange(prof.size) * DX
    pd.DataFrame({"distance_m": x, "elevation_m": prof}).to_csv(tmp / "reference.csv", index=False)
    recs = [
        _halfcar_file(tmp / f"cal{v:g}.csv", CAR_TRUE, prof, 37.3, v, 700.0, rng)
        for v in (12.0, 18.0)
    ]
    return tmp, recs


@pytest.mark.heavy
def test_calibrate_then_estimate_calibrated(calibrated, capsys):
    tmp, recs = calibrated
    out = tmp / "car.cal.yaml"
    status, text, err = main_out(
        capsys, ["calibrate", *recs, "--reference", tmp / "reference.csv", "--out", out]
    )
    assert status == 0, err
    assert (
        "starts at 37." in err
        and "at 37.30 m on the reference" in text
        and "R^2 = " in text
        and "cycles/m" in text
        and "k_front = " in text
    )
    data = yaml.safe_load(out.read_text())
    assert data["on_bound"] == [] and min(data["r2"]) > 0.99
    assert data["offsets_m"] == pytest.approx([37.3, 37.3], abs=0.05)
    # a survey at 15 m/s over another class C road
    rng = np.random.default_rng(9)
    road = iso8608.taper(iso8608.profile("C", 500.0, DX, rng), DX, 5.0)
    survey = _halfcar_file(tmp / "survey.csv", CAR_TRUE, road, 0.0, 15.0, 480.0, rng)
    status, text, err = main_out(capsys, ["estimate", survey, "--calibration", out, "--json"])
    assert status == 0, err
    doc = json.loads(text)
    assert doc["calibrated"] is True and doc["calibration"]["kind"] == "half-car"
    assert doc["estimator"] == drive.CALIBRATED and doc["calibration_note"] is None
    errs = []
    for seg in doc["segments"]:
        if seg["flag"]:
            continue
        a, b = int(round(seg["start_m"] / DX)), int(round(seg["end_m"] / DX))
        true = iri.iri(road[a : b + 1], DX)
        errs.append(abs(seg["iri_m_per_km"] / true - 1))
    assert len(errs) >= 3
    assert max(errs) < 0.10, errs  # measured 1.5 % at most (uncalibrated adaptive: 17 to 21 % low)
    status, text, err = main_out(capsys, ["estimate", survey, "--calibration", out])
    assert status == 0 and "calibrated (" in text and "trusted band" in text


@pytest.mark.heavy
def test_calibrate_that_predicts_badly_is_refused(calibrated, capsys, monkeypatch):
    """The command's handling of a calibration that predicts its drive badly (the threshold
    raised above any fit's R^2: what is tested here is that the command says so, with the
    reason, and writes nothing unless told to)."""
    from roadest.calibration import fit

    tmp, recs = calibrated
    monkeypatch.setattr(fit, "PREDICT_R2_MIN", 1.0)
    out = tmp / "refused.yaml"
    status, text, err = main_out(capsys, ["calibrate", recs[0], "--reference", tmp / "reference.csv",
                                          "--out", out])  # fmt: skip
    errors = [ln for ln in err.splitlines() if ln.startswith("roadest: error:")]
    assert (
        status == 1 and len(errors) == 1 and "R^2" in errors[0] and "--allow-refused" in errors[0]
    )
    assert "FAILURE: drive 0 is predicted by its own fit with R^2 " in text
    assert not out.exists()
    status, text, err = main_out(capsys, ["calibrate", recs[0], "--reference", tmp / "reference.csv",
                                          "--out", out, "--allow-refused", "--json"])  # fmt: skip
    doc = json.loads(text)
    assert status == 0 and doc["failed"] is True and doc["predicted_r2"][0] > 0.99 and out.exists()
