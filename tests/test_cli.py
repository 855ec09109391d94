"""Tests of the ``roadest`` console command (roadest.cli).

Every bad recording, speed or car file listed in issues 8 and 15 gives a clear one-line
error on stderr and exit status 1, writes no output file, and never shows a traceback (the
end-to-end tests run the installed console script in a subprocess, where a traceback would
show). The acceptance test simulates a class C recording at 15 m/s and 9.5 dB with
``roadest simulate``, estimates it with ``roadest estimate --estimator wiener --json`` on the
nominal (paper's) car, and checks the class and the IRI against the true profile's IRI.

IRI comparison stretch: the estimate has start-up and end transients, so ``estimate``
reports Gd(n0) and IRI on the central stretch only, leaving out ``roadest.cli.MARGIN_M``
(20 m, the study's margin_m) at each end. The truth's IRI is computed here from the
recording's ``true_elevation_m`` column over the same stretch. The varying-speed drive, the
positions and the segment report are tested in tests/test_recording.py; measured profiles
(``roadest iri``) in tests/test_profiles.py.
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from roadest import cli, drive, iri, iso8608, noise, vehicle
from roadest import recording as recording_mod

SPEED = 15.0
DT = 1e-3


def roadest_command() -> list[str]:
    """The installed console script if present (checks the entry point), else the module."""
    script = Path(sys.executable).with_name("roadest")
    return [str(script)] if script.exists() else [sys.executable, "-m", "roadest.cli"]


def run(*args, cwd=None):
    return subprocess.run(
        roadest_command() + [str(a) for a in args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A valid 100 m recording (class C, 15 m/s, 9.5 dB) as a DataFrame, built with the library."""
    rng = np.random.default_rng(2024)
    dx = 0.05
    road = iso8608.taper(iso8608.profile("C", 100.0, dx, rng), dx, 5.0)
    road_t = vehicle.road_to_time(road, dx, SPEED, DT)
    resp = vehicle.simulate(vehicle.PAPER_CAR, road_t, DT).sensors()
    df = pd.DataFrame({"time": np.arange(road_t.size) * DT})
    for s in ("a1", "a2", "deflection"):
        df[s] = noise.add_noise(resp[s], 9.5, rng)
    return df


def write(tmp_path, df, name="rec.csv"):
    path = tmp_path / name
    if path.suffix == ".parquet":
        df.to_parquet(path, index=False)
    else:
        df.to_csv(path, index=False)
    return path


def assert_clear_error(capsys, argv, *words):
    """main(argv) returns 1 and prints exactly one 'roadest: error:' line naming ``words``."""
    status = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert status == 1
    lines = [ln for ln in captured.err.splitlines() if ln.startswith("roadest: error:")]
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    for w in words:
        assert w.lower() in lines[0].lower(), lines[0]
    assert captured.out == ""
    return lines[0]


# --------------------------------------------------------------------------- good input


def test_valid_recording_csv_and_parquet_agree(tmp_path, capsys, recording):
    results = []
    for name in ("rec.csv", "rec.parquet"):
        path = write(tmp_path, recording, name)
        assert cli.main(["estimate", str(path), "--speed", str(SPEED), "--json"]) == 0
        results.append(json.loads(capsys.readouterr().out))
    assert set(results[0]) >= {"estimator", "gd_n0", "iso_class", "iri_m_per_km", "segments"}
    assert results[0]["iso_class"] == results[1]["iso_class"]
    assert results[0]["iri_m_per_km"] == pytest.approx(results[1]["iri_m_per_km"], rel=1e-6)
    seg = results[0]["segments"][0]
    assert seg["start_m"] == pytest.approx(cli.MARGIN_M, abs=0.05)


def test_speed_kmh_equals_speed(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert cli.main(["estimate", str(path), "--speed", str(SPEED), "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert cli.main(["estimate", str(path), "--speed-kmh", str(SPEED * 3.6), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a["iri_m_per_km"] == pytest.approx(b["iri_m_per_km"], rel=1e-9)


def test_human_output_and_written_profile(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    out, plot = tmp_path / "profile.csv", tmp_path / "profile.png"
    assert (
        cli.main(
            ["estimate", str(path), "--speed", str(SPEED), "--out", str(out), "--plot", str(plot)]
        )
        == 0
    )
    captured = capsys.readouterr()
    assert "m/km" in captured.out and "ISO 8608 class" in captured.out and "m^3" in captured.out
    assert "reading" in captured.err  # progress goes to stderr
    prof = pd.read_csv(out)
    assert list(prof.columns) == ["distance_m", "elevation_m", "reported"]
    length = (len(recording) - 1) * SPEED * DT
    assert len(prof) == int(np.floor(length / recording_mod.DX_M + 1e-9)) + 1
    np.testing.assert_allclose(np.diff(prof["distance_m"]), recording_mod.DX_M, rtol=1e-6)
    reported = prof["distance_m"][prof["reported"]]
    assert reported.min() == pytest.approx(cli.MARGIN_M, abs=recording_mod.DX_M)
    assert reported.max() == pytest.approx(length - cli.MARGIN_M, abs=recording_mod.DX_M)
    assert plot.stat().st_size > 1000


def test_car_file_is_used(tmp_path, capsys, recording):
    """A car file with the paper's values gives the paper car's result; a heavier car does not."""
    path = write(tmp_path, recording)
    same, heavy = tmp_path / "same.yaml", tmp_path / "heavy.yaml"
    p = vehicle.PAPER_CAR
    same.write_text("".join(f"{f}: {getattr(p, f)}\n" for f in vehicle.FIELDS))
    heavy.write_text(
        "".join(f"{f}: {getattr(p, f) * (2.0 if f == 'm1' else 1.0)}\n" for f in vehicle.FIELDS)
    )
    res = []
    for car in (None, same, heavy):
        argv = ["estimate", str(path), "--speed", str(SPEED), "--estimator", "wiener", "--json"] + (
            [] if car is None else ["--car", str(car)]
        )
        assert cli.main(argv) == 0
        res.append(json.loads(capsys.readouterr().out)["iri_m_per_km"])
    assert res[1] == pytest.approx(res[0], rel=1e-12)
    assert abs(res[2] - res[0]) > 0.01 * res[0]


# --------------------------------------------------------------------------- acceptance


@pytest.mark.heavy
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_class_c_wiener_gives_class_and_iri_within_10_percent(tmp_path, seed):
    rec = tmp_path / "recording.csv"
    sim = run(
        "simulate",
        "--class",
        "C",
        "--speed",
        SPEED,
        "--length",
        140,
        "--snr-db",
        9.5,
        "--seed",
        seed,
        "--out",
        rec,
    )
    assert sim.returncode == 0, sim.stderr
    est = run("estimate", rec, "--speed", SPEED, "--estimator", "wiener", "--json")
    assert est.returncode == 0, est.stderr
    result = json.loads(est.stdout)
    assert result["iso_class"] == "C"

    df = pd.read_csv(rec)
    truth = df["true_elevation_m"].to_numpy()
    dx = SPEED * np.median(np.diff(df["time"]))
    k = int(round(cli.MARGIN_M / dx))  # the same central stretch as the CLI
    iri_true = iri.iri(truth[k : truth.size - k], dx)
    assert 2.0 < iri_true < 30.0
    assert result["iri_m_per_km"] == pytest.approx(iri_true, rel=0.025)  # 0.07, 0.83, 0.41 %
    # the class of the truth over the same stretch is C too (the test checks the estimator, not luck)
    assert iso8608.classify(iso8608.fit_gd_n0(truth[k : truth.size - k], dx, cli.FIT_BAND)) == "C"


def test_simulate_writes_the_documented_columns(tmp_path, capsys):
    rec = tmp_path / "r.parquet"
    argv = [
        "simulate",
        "--class",
        "B",
        "--speed-kmh",
        "72",
        "--length",
        "80",
        "--sensors",
        "a1,deflection",
        "--snr-db",
        "inf",
        "--seed",
        "5",
    ]
    assert cli.main(argv + ["--out", str(rec)]) == 0
    assert "true_elevation_m" in capsys.readouterr().out
    df = pd.read_parquet(rec)
    assert list(df.columns) == ["time", "a1", "deflection", "true_elevation_m"]
    np.testing.assert_allclose(np.diff(df["time"]), DT, rtol=1e-9)
    # clean recording: a1 is exactly the simulated response to the written true road
    resp = vehicle.simulate(vehicle.PAPER_CAR, df["true_elevation_m"].to_numpy(), DT)
    np.testing.assert_allclose(df["a1"], resp.a1, rtol=1e-9, atol=1e-12)
    assert df["true_elevation_m"].iloc[0] == 0.0  # tapered start


def test_simulate_seed_reproducible(tmp_path, capsys):
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    for p, seed in ((a, "9"), (b, "9"), (c, "10")):
        assert (
            cli.main(
                [
                    "simulate",
                    "--class",
                    "D",
                    "--speed",
                    "10",
                    "--length",
                    "30",
                    "--seed",
                    seed,
                    "--out",
                    str(p),
                ]
            )
            == 0
        )
    capsys.readouterr()
    assert a.read_text() == b.read_text()
    assert a.read_text() != c.read_text()


# --------------------------------------------------------------------------- bad input, one test per case


def test_missing_file(tmp_path, capsys):
    assert_clear_error(
        capsys, ["estimate", tmp_path / "nope.csv", "--speed", SPEED], "does not exist"
    )


@pytest.mark.heavy
def test_missing_file_console_script_has_no_traceback(tmp_path):
    res = run("estimate", tmp_path / "nope.csv", "--speed", SPEED)
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith("roadest: error:")


def test_missing_time_column(tmp_path, capsys, recording):
    path = write(tmp_path, recording.rename(columns={"time": "clock"}))  # "t" is read as time
    assert_clear_error(capsys, ["estimate", path, "--speed", SPEED], "no time", "clock")


def test_missing_sensor_columns(tmp_path, capsys, recording):
    path = write(tmp_path, recording[["time"]].assign(temperature=1.0))
    assert_clear_error(capsys, ["estimate", path, "--speed", SPEED], "no acceleration", "a1")


def test_non_increasing_time(tmp_path, capsys, recording):
    df = recording.copy()
    df.loc[500, "time"] = df.loc[498, "time"]  # a repeated time is merged by the reader
    path = write(tmp_path, df)
    assert_clear_error(capsys, ["estimate", path, "--speed", SPEED], "backwards", "row 500")


def test_jitter_and_a_dropped_sample_are_resampled(tmp_path, capsys, recording):
    """Steps 8 % off the median both ways and one dropped sample: resampled, same result."""
    path = write(tmp_path, recording, "clean.csv")
    assert (
        cli.main(["estimate", str(path), "--speed", str(SPEED), "--estimator", "wiener", "--json"])
        == 0
    )
    clean = json.loads(capsys.readouterr().out)
    df = recording.copy()
    df["time"] = df["time"] + np.where(np.arange(len(df)) % 2 == 0, 0.04 * DT, -0.04 * DT)
    df = df.drop(index=3000)
    path = write(tmp_path, df, "jitter.csv")
    assert (
        cli.main(["estimate", str(path), "--speed", str(SPEED), "--estimator", "wiener", "--json"])
        == 0
    )
    jit = json.loads(capsys.readouterr().out)
    assert jit["recording"]["resampled"] and jit["recording"]["irregular_steps"] >= 1
    assert jit["iri_m_per_km"] == pytest.approx(clean["iri_m_per_km"], rel=0.02)


def test_nan_gap_in_sensor(tmp_path, capsys, recording):
    df = recording.copy()
    df.loc[2000:2100, "a1"] = np.nan
    path = write(tmp_path, df)
    assert_clear_error(capsys, ["estimate", path, "--speed", SPEED], "'a1'", "NaN", "row 2000")


def test_nan_gap_in_time(tmp_path, capsys, recording):
    df = recording.copy()
    df.loc[10, "time"] = np.nan
    path = write(tmp_path, df)
    assert_clear_error(capsys, ["estimate", path, "--speed", SPEED], "time", "row 10", "nan")


def test_recording_too_short(tmp_path, capsys, recording):
    path = write(tmp_path, recording.iloc[: int(40.0 / SPEED / DT)])  # 40 m
    line = assert_clear_error(capsys, ["estimate", path, "--speed", SPEED], "could be estimated")
    assert f"needs {2 * cli.MARGIN_M + cli.MIN_STRETCH_M:.0f} m" in line


def test_sensor_needed_by_estimator_missing(tmp_path, capsys, recording):
    path = write(tmp_path, recording[["time", "a2", "deflection"]])
    assert_clear_error(
        capsys,
        ["estimate", path, "--speed", SPEED, "--estimator", "wiener"],
        "no acceleration",
        "give a1",
    )


@pytest.mark.parametrize(
    "flag, value",
    [("--speed", "0"), ("--speed", "-15"), ("--speed-kmh", "-54"), ("--speed", "nan")],
)
def test_non_positive_speed(tmp_path, capsys, recording, flag, value):
    path = write(tmp_path, recording)
    assert_clear_error(capsys, ["estimate", path, flag, value], "speed", "> 0")


@pytest.mark.parametrize(
    "text, words",
    [
        ("m1: [372\nm2: 59\n", ("not valid YAML",)),
        ("- 372\n- 59\n", ("mapping",)),
        ("m1: 372\nm2: 59\nk1: 36540\nk2: 242000\n", ("missing c1",)),
        ("m1: 372\nm2: 59\nk1: 36540\nk2: 242000\nc1: 3300\nc3: 1\n", ("unknown c3",)),
        ("m1: 372\nm2: 59\nk1: 36540\nk2: 242000\nc1: 3300\nc2: -1\n", ("c2", ">= 0")),
        (
            "m1: 372\nm2: 59\nk1: 36540\nk2: 242000\nc1: 3300\ndamper_ratio: 0\n",
            ("damper_ratio", "> 0"),
        ),
        ("m1: -372\nm2: 59\nk1: 36540\nk2: 242000\nc1: 3300\n", ("m1", "> 0")),
        ("m1: heavy\nm2: 59\nk1: 36540\nk2: 242000\nc1: 3300\n", ("m1", "> 0")),
    ],
)
def test_malformed_car_file(tmp_path, capsys, recording, text, words):
    path = write(tmp_path, recording)
    car = tmp_path / "car.yaml"
    car.write_text(text)
    assert_clear_error(
        capsys, ["estimate", path, "--speed", SPEED, "--car", car], "car file", *words
    )


def test_missing_car_file(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert_clear_error(
        capsys,
        ["estimate", path, "--speed", SPEED, "--car", tmp_path / "none.yaml"],
        "car file",
        "does not exist",
    )


def test_unknown_estimator(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert_clear_error(
        capsys,
        ["estimate", path, "--speed", SPEED, "--estimator", "magic"],
        "unknown estimator",
        "wiener",
    )


def test_oracle_estimator_refused(tmp_path, capsys, recording):
    """A user's recording has no true road, so oracles (which need it) are refused by name."""
    from roadest import estimators

    oracles = [n for n in estimators.NAMES if estimators.is_oracle(n)]
    if not oracles:
        pytest.skip("no oracle estimator registered")
    path = write(tmp_path, recording)
    assert_clear_error(
        capsys, ["estimate", path, "--speed", SPEED, "--estimator", oracles[0]], "oracle", "wiener"
    )


def test_unreadable_file(tmp_path, capsys):
    path = tmp_path / "rec.parquet"
    path.write_bytes(b"not a parquet file at all")
    assert_clear_error(capsys, ["estimate", path, "--speed", SPEED], "cannot read")


@pytest.mark.parametrize(
    "args, words",
    [
        (["--class", "Z", "--speed", "15", "--length", "50"], ("--class",)),
        (["--class", "C", "--speed", "-1", "--length", "50"], ("speed", "> 0")),
        (["--class", "C", "--speed", "15", "--length", "0"], ("--length",)),
        (["--class", "C", "--speed", "15", "--length", "50", "--sensors", "a1,a3"], ("--sensors",)),
        (["--class", "C", "--speed", "15", "--length", "50", "--dt", "0.05"], ("--dt",)),
        (
            ["--class", "C", "--speed", "15", "--length", "50", "--waviness", "0.5"],
            ("waviness", "[1, 4]"),
        ),
        (
            ["--class", "C", "--speed", "15", "--length", "50", "--waviness", "4.5"],
            ("waviness", "[1, 4]"),
        ),
        (["--class", "C", "--speed", "15", "--length", "50", "--rate", "20"], ("--rate", "twice")),
        (
            ["--class", "C", "--speed", "15", "--length", "50", "--rate", "2000"],
            ("--rate", "1/--dt"),
        ),
        (["--speed", "15", "--length", "50"], ("--class", "--profile")),
        (
            ["--class", "C", "--speed", "15", "--length", "50", "--events", "none.yaml"],
            ("events", "does not exist"),
        ),
    ],
)
def test_simulate_bad_arguments(tmp_path, capsys, args, words):
    assert_clear_error(capsys, ["simulate", *args, "--out", tmp_path / "x.csv"], *words)
    assert not (tmp_path / "x.csv").exists()


def test_bad_output_names_fail_before_any_work(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert_clear_error(
        capsys, ["estimate", path, "--speed", SPEED, "--out", tmp_path / "p.xlsx"], "--out", ".csv"
    )
    assert_clear_error(
        capsys, ["estimate", path, "--speed", SPEED, "--plot", tmp_path / "p.bmp"], "--plot", ".png"
    )
    assert not list(tmp_path.glob("p.*"))


def test_usage_error_exit_status_2(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["estimate"])
    assert exc.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_margin_and_band_documented_values():
    """The CLI's stretch and band are the study's defaults (config margin_m, metrics band)."""
    from roadest import metrics

    assert cli.MARGIN_M == metrics.DEFAULT_MARGIN_M
    assert cli.FIT_BAND == metrics.DEFAULT_BAND
    assert math.isclose(iri.BASE_M, 0.25)


# ------------------------------------------------------- bad input: one error line, nothing written


OUTPUTS = ("out.csv", "report.csv", "plot.png")


def assert_fails_writing_nothing(
    capsys, tmp_path, argv, *words, outputs=("--out", "--report", "--plot")
):
    """The command fails with one clear line and none of its output files exists afterwards."""
    names = dict(zip(("--out", "--report", "--plot"), OUTPUTS))
    extra = [a for o in outputs for a in (o, tmp_path / names[o])]
    line = assert_clear_error(capsys, [*argv, *extra], *words)
    for o in outputs:
        assert not (tmp_path / names[o]).exists(), o
    return line


def test_error_non_increasing_time_writes_nothing(tmp_path, capsys, recording):
    df = recording.copy()
    df.loc[700, "time"] = df.loc[698, "time"]
    path = write(tmp_path, df)
    assert_fails_writing_nothing(
        capsys, tmp_path, ["estimate", path, "--speed", SPEED], "backwards", "row 700"
    )


def test_error_gap_names_its_time(tmp_path, capsys, recording):
    df = recording.drop(index=range(4000, 4010))  # 11 ms without a sample after t = 3.999 s
    path = write(tmp_path, df)
    assert_fails_writing_nothing(
        capsys,
        tmp_path,
        ["estimate", path, "--speed", SPEED],
        "gap",
        "t = 3.999 s",
        "5 median steps",
    )


def test_error_rate_below_40_hz(tmp_path, capsys, recording):
    path = write(tmp_path, recording.iloc[::40])  # 25 Hz
    assert_fails_writing_nothing(
        capsys, tmp_path, ["estimate", path, "--speed", SPEED], "time unit", "--time-unit"
    )
    assert_fails_writing_nothing(
        capsys,
        tmp_path,
        ["estimate", path, "--speed", SPEED, "--time-unit", "s"],
        "25 Hz",
        "40 to 2000 Hz",
    )


def test_error_negative_speed(tmp_path, capsys, recording):
    df = recording.assign(speed=SPEED)
    df.loc[1234, "speed"] = -1.0
    path = write(tmp_path, df)
    assert_fails_writing_nothing(
        capsys, tmp_path, ["estimate", path], "speed must be >= 0", "row 1234", "'speed'"
    )


def test_error_missing_speed_value(tmp_path, capsys, recording):
    df = recording.assign(speed_kmh=SPEED * 3.6)
    df.loc[321, "speed_kmh"] = np.nan
    path = write(tmp_path, df)
    assert_fails_writing_nothing(
        capsys, tmp_path, ["estimate", path], "speed is missing", "row 321", "'speed'"
    )


def test_error_no_speed_at_all(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert_fails_writing_nothing(
        capsys, tmp_path, ["estimate", path], "gives no speed", "'speed'", "lat", "constant"
    )


@pytest.mark.parametrize(
    "flag, value, column", [("--speed", "15", "speed"), ("--speed-kmh", "54", "speed_kmh")]
)
def test_error_speed_flag_with_speed_column(tmp_path, capsys, recording, flag, value, column):
    path = write(tmp_path, recording.assign(**{column: 15.0}))
    assert_fails_writing_nothing(
        capsys,
        tmp_path,
        ["estimate", path, flag, value],
        flag,
        f"'{column}' column",
        "one way only",
    )


def test_error_nan_in_sensor_writes_nothing(tmp_path, capsys, recording):
    df = recording.copy()
    df.loc[2500, "deflection"] = np.nan
    path = write(tmp_path, df)
    assert_fails_writing_nothing(
        capsys, tmp_path, ["estimate", path, "--speed", SPEED], "'deflection'", "NaN", "row 2500"
    )


@pytest.mark.parametrize("unit", ["km", "miles", "M"])
def test_error_unknown_segment_unit(tmp_path, capsys, recording, unit):
    path = write(tmp_path, recording)
    assert_fails_writing_nothing(
        capsys,
        tmp_path,
        ["estimate", path, "--speed", SPEED, "--segment-unit", unit],
        "segment unit",
        repr(unit),
        "m, mi",
    )


def test_error_profile_with_non_increasing_distance(tmp_path, capsys):
    x = np.arange(1000) * 0.05
    x[400] = x[398]
    prof = tmp_path / "p.csv"
    pd.DataFrame({"distance_m": x, "elevation_m": np.sin(x)}).to_csv(prof, index=False)
    assert_fails_writing_nothing(
        capsys,
        tmp_path,
        ["iri", prof],
        "strictly increasing",
        "point 400",
        outputs=("--report", "--plot"),
    )


def test_error_geojson_needs_positions(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert_clear_error(
        capsys,
        ["estimate", path, "--speed", SPEED, "--report", tmp_path / "s.geojson"],
        "GeoJSON needs positions",
    )
    assert_clear_error(
        capsys, ["estimate", path, "--speed", SPEED, "--out", tmp_path / "s.geojson"], "--report"
    )
    assert not list(tmp_path.glob("s.*"))


@pytest.mark.heavy
def test_console_script_error_is_one_line_and_exit_1(tmp_path, recording):
    df = recording.assign(speed=SPEED)
    path = write(tmp_path, df)
    res = run("estimate", path, "--speed", SPEED, "--report", tmp_path / "r.csv")
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith("roadest: error: --speed was given")
    assert not (tmp_path / "r.csv").exists()


# --------------------------------------------------------------------------- the default estimator


def test_default_estimator_is_adaptive_and_says_what_it_identified(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert cli.main(["estimate", str(path), "--speed", str(SPEED)]) == 0
    captured = capsys.readouterr()
    assert "with 'adaptive'" in captured.err
    assert re.search(r"identified m1 = [\d.]+ kg \(\+-[\d.]+ %\), k1 = ", captured.err)
    assert " N/m, c1 = " in captured.err and "N s/m" in captured.err
    assert "by 'adaptive'" in captured.out
    assert cli.main(["estimate", str(path), "--speed", str(SPEED), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["estimator"] == "adaptive"
    ident = res["stretches"][0]["identified"]
    # the identified car is plausible: within a factor 1.5 of the car that drove (the nominal)
    for k in ("m1", "k1", "c1"):
        assert 1 / 1.5 < ident[k] / getattr(vehicle.PAPER_CAR, k) < 1.5
    # and within three of its stated standard deviations (the Fisher information's)
    assert abs(math.log(ident["m1"] / vehicle.PAPER_CAR.m1)) < 3 * ident["m1_sd_pct"] / 100


def test_a_car_identified_from_a1_alone_says_the_recording_does_not_determine_it(
    tmp_path, capsys, recording
):
    """adaptive on a1 alone says, in the text and the JSON, that the car comes from its road
    prior (every car has a twin road at one speed: tests/test_adaptive.py); with the wheel's
    sensors, or with wiener (which identifies nothing), it does not."""
    runs = {
        "a1 adaptive": (recording[["time", "a1"]], "adaptive"),
        "a1 wiener": (recording[["time", "a1"]], "wiener"),
        "wheel adaptive": (recording, "adaptive"),
    }
    for label, (df, name) in runs.items():
        path = write(tmp_path, df, f"{label.replace(' ', '_')}.csv")
        argv = ["estimate", str(path), "--speed", str(SPEED), "--estimator", name]
        assert cli.main(argv) == 0
        said = capsys.readouterr().err
        assert cli.main([*argv, "--json"]) == 0
        notes = json.loads(capsys.readouterr().out)["car_notes"]
        expected = label == "a1 adaptive"
        assert (drive.A1_CAR_NOTE in notes) is expected, label
        assert ("does not determine the car" in said) is expected, label


def test_wiener_still_runs_on_request(tmp_path, capsys, recording):
    path = write(tmp_path, recording)
    assert cli.main(["estimate", str(path), "--speed", str(SPEED), "--estimator", "wiener"]) == 0
    captured = capsys.readouterr()
    assert "with 'wiener'" in captured.err and "identified" not in captured.err


# --------------------------------------------------------------------------- simulate's world


def _simulate(tmp_path, name, *extra):
    out = tmp_path / f"{name}.parquet"
    argv = ["simulate", "--speed", "15", "--seed", "3", "--snr-db", "inf", "--out", str(out)]
    assert cli.main([*argv, *map(str, extra)]) == 0
    return pd.read_parquet(out)


def test_simulate_waviness_gives_the_iso_slope(tmp_path, capsys):
    """The recorded true road follows Gd(n0) (n/n0)^-w: its fitted w (Welch, 0.05-1 cycles/m)
    within 3 times the scatter of one 1 km profile (0.03) of the asked one."""
    for w in (1.5, 3.0):
        df = _simulate(tmp_path, f"w{w}", "--class", "C", "--length", "1000", "--waviness", w)
        dx = 15.0 * DT
        _, fitted = iso8608.fit_waviness(df["true_elevation_m"].to_numpy(), dx, nperseg=4096)
        assert fitted == pytest.approx(w, abs=0.1)
    capsys.readouterr()


def test_simulate_events_are_on_the_road(tmp_path, capsys):
    """A 3 cm pothole at 60 m and a 5 cm hump at 100 m: the road with them minus the same
    seed's road without them is the events' closed-form shape (depth and height at their
    centres; the 0.6 m pothole is wider than the 250 mm tyre footprint, so it keeps its
    depth), and nothing elsewhere."""
    events = tmp_path / "ev.yaml"
    events.write_text(
        "- {kind: pothole, at_m: 60, length_m: 0.6, depth_m: 0.03}\n"
        "- {kind: hump, at_m: 100, length_m: 3.7, height_m: 0.05}\n"
    )
    plain = _simulate(tmp_path, "plain", "--class", "C", "--length", "150")
    bumpy = _simulate(tmp_path, "bumpy", "--class", "C", "--length", "150", "--events", events)
    diff = (bumpy["true_elevation_m"] - plain["true_elevation_m"]).to_numpy()
    x = bumpy["time"].to_numpy() * 15.0
    assert diff[np.argmin(np.abs(x - 60))] == pytest.approx(-0.03, abs=1e-4)
    assert diff[np.argmin(np.abs(x - 100))] == pytest.approx(0.05, abs=2e-4)
    away = (np.abs(x - 60) > 0.6) & (np.abs(x - 100) > 2.1)
    assert np.max(np.abs(diff[away])) < 1e-12
    assert not np.allclose(bumpy["a1"], plain["a1"])
    capsys.readouterr()


def test_simulate_logger_rate_and_real_car(tmp_path, capsys):
    """--rate 100: one sample per 10 ms, the true road at those instants (the 1 kHz run's
    every 10th sample, same seed); a car file with the real car's fields is driven."""
    car = tmp_path / "car.yaml"
    car.write_text("m1: 372\nm2: 59\nk1: 36540\nk2: 242000\nc1: 3300\nc2: 300\ndamper_ratio: 3\n")
    fast = _simulate(tmp_path, "fast", "--class", "C", "--length", "100", "--car", car)
    slow = _simulate(
        tmp_path, "slow", "--class", "C", "--length", "100", "--car", car, "--rate", 100
    )
    np.testing.assert_allclose(np.diff(slow["time"]), 0.01, rtol=1e-9)
    assert len(slow) == (len(fast) - 1) // 10 + 1
    np.testing.assert_allclose(
        slow["true_elevation_m"], fast["true_elevation_m"].to_numpy()[::10], atol=1e-12
    )
    # the logger's anti-alias filter keeps the body's motion (well below its 40 Hz cut-off)
    np.testing.assert_allclose(
        slow["deflection"],
        fast["deflection"].to_numpy()[::10],
        atol=0.02 * fast["deflection"].std(),
    )
    linear = _simulate(tmp_path, "linear", "--class", "C", "--length", "100")
    assert not np.allclose(fast["a1"], linear["a1"])  # the damper 1:3 and c2 change the ride
    assert "damper_ratio = 3" in capsys.readouterr().err


def test_simulate_measured_profile(tmp_path, capsys):
    """--profile: the road is a window of the file's profile, grade removed (a 2 % grade
    added to the file is gone from the recorded road)."""
    rng = np.random.default_rng(0)
    x = np.arange(0, 400, 0.1)
    rough = iso8608.profile("B", 399.9, 0.1, rng)
    z = rough + 0.02 * x
    prof = tmp_path / "prof.csv"
    pd.DataFrame({"distance_m": x, "elevation_m": z}).to_csv(prof, index=False)
    df = _simulate(tmp_path, "measured", "--profile", prof, "--length", "200")
    road = df["true_elevation_m"].to_numpy()
    slope = np.polyfit(df["time"] * 15.0, road, 1)[0]
    assert abs(slope) < 2e-4  # the 2 % grade removed
    capsys.readouterr()
    gd = iso8608.fit_gd_n0(road[2000:-2000], 15.0 * DT)  # the roughness kept: class B's level
    assert iso8608.classify(gd) == "B" and gd == pytest.approx(iso8608.GD_N0["B"], rel=0.5)
    err = assert_clear_error(
        capsys,
        [
            "simulate",
            "--profile",
            prof,
            "--speed",
            "15",
            "--length",
            "500",
            "--out",
            tmp_path / "x.csv",
        ],
        "--length",
        "longer than the profile",
    )
    assert "500" in err
    assert_clear_error(
        capsys,
        [
            "simulate",
            "--profile",
            prof,
            "--class",
            "C",
            "--speed",
            "15",
            "--length",
            "50",
            "--out",
            tmp_path / "x.csv",
        ],
        "--class",
        "--profile",
    )
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.heavy
def test_module_entry_point_runs_the_command(tmp_path):
    """``python -m roadest.cli`` is the command too (the package's __main__)."""
    proc = subprocess.run(
        [sys.executable, "-m", "roadest.cli", "iri", str(tmp_path / "none.csv")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1].startswith("roadest: error:")
    assert "does not exist" in proc.stderr and "Traceback" not in proc.stderr


# --------------------------------------------------------------------------- a car that is not the nominal one

OFF_CAR = vehicle.PAPER_CAR.replace(
    m1=1.4 * vehicle.PAPER_CAR.m1, k1=0.6 * vehicle.PAPER_CAR.k1, c1=1.4 * vehicle.PAPER_CAR.c1
)
"""The README's "car off": m1 40 % heavier, k1 40 % softer, c1 40 % stiffer than nominal."""


@pytest.fixture(scope="module")
def off_recording(tmp_path_factory):
    """340 m of class C at 15 m/s driven by OFF_CAR, 9.5 dB on every sensor (the library, not
    ``roadest simulate``), and the true road's IRI over the stretch ``estimate`` reports."""
    rng = np.random.default_rng(77)
    dx = 0.05
    road = iso8608.taper(iso8608.profile("C", 340.0, dx, rng), dx, 5.0)
    road_t = vehicle.road_to_time(road, dx, SPEED, DT)
    resp = vehicle.simulate(OFF_CAR, road_t, DT).sensors()
    df = pd.DataFrame({"time": np.arange(road_t.size) * DT})
    for s in ("a1", "a2", "deflection"):
        df[s] = noise.add_noise(resp[s], 9.5, rng)
    path = tmp_path_factory.mktemp("off") / "off.csv"
    df.to_csv(path, index=False)
    k = int(round(cli.MARGIN_M / (SPEED * DT)))
    return path, iri.iri(road_t[k : road_t.size - k], SPEED * DT)


def test_default_estimator_identifies_a_car_that_is_not_the_nominal(capsys, off_recording):
    """On a recording driven by a car 40 % off the nominal one, the identified m1, k1, c1 move
    from the nominal (where ``estimate`` starts) most of the way to the true car: returning
    the nominal would fail. Measured: 3.1, 3.5 and 2.8 % below the true values."""
    path, _ = off_recording
    assert cli.main(["estimate", str(path), "--speed", str(SPEED), "--json"]) == 0
    ident = json.loads(capsys.readouterr().out)["stretches"][0]["identified"]
    for k in ("m1", "k1", "c1"):
        true, nominal = getattr(OFF_CAR, k), getattr(vehicle.PAPER_CAR, k)
        assert abs(math.log(ident[k] / true)) < 0.25 * abs(math.log(nominal / true)), k


def test_iri_on_a_car_that_is_not_the_nominal(capsys, off_recording):
    """``roadest estimate`` with the default nominal car on the OFF_CAR recording: the default
    estimator's IRI within 4 % of the true road's (measured 1.31 % low), while ``wiener``,
    which trusts the nominal car, is off by far more (measured 17.0 % low; the README: 18 to
    25 % on its roads)."""
    path, iri_true = off_recording
    out = {}
    for name in ("adaptive", "wiener"):
        argv = ["estimate", str(path), "--speed", str(SPEED), "--estimator", name, "--json"]
        assert cli.main(argv) == 0
        out[name] = json.loads(capsys.readouterr().out)["iri_m_per_km"] / iri_true - 1
    print(f"IRI error: adaptive {out['adaptive']:+.2%}, wiener {out['wiener']:+.2%}")
    assert abs(out["adaptive"]) < 0.04
    assert abs(out["wiener"]) > 0.1
