"""Tests of roadest.logger_files: phone loggers' exports read as written.

References: the real phyphox exports (tests/data/phyphox-gyor, cut, and
tests/data/phyphox-gyor-whole, the whole drives) counted independently with pandas (rows repeating a time,
fixes with a stated accuracy above the threshold); gravity's direction against the rotation
that made a synthetic tilted phone; Sensor Logger exports written here in the documented
format (github.com/tszheichoi/awesome-sensor-logger, UNITS.md: ``time`` epoch ns, x/y/z
m/s^2, iOS signs opposite to Android's), labelled as written by this test.
"""

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roadest import logger_files, recording
from roadest.logger_files import RecordingError

DATA = Path(__file__).parent / "data" / "phyphox-gyor"
WHOLE = Path(__file__).parent / "data" / "phyphox-gyor-whole"
"""The five whole drives, each a zip of its export folder as the app wrote it."""
RUNS = ("q1_00", "q2_00", "q2_01", "q3_01", "test_00")


def independent_counts(acc: pd.DataFrame, loc: pd.DataFrame, max_acc=20.0):
    """Rows repeating the previous time, and fixes with poor accuracy, counted with pandas."""
    repeated = int((acc.iloc[:, 0].diff() == 0).sum())
    poor = int((loc["Horizontal Accuracy (m)"] > max_acc).sum())
    good = loc[loc["Horizontal Accuracy (m)"] <= max_acc]
    loc_repeated = int((good.iloc[:, 0].diff() == 0).sum())
    return repeated, poor, loc_repeated


def check_phyphox(df, report, acc, loc):
    repeated, poor, loc_repeated = independent_counts(acc, loc)
    assert report.format == "phyphox" and report.acceleration == "with gravity"
    assert report.rows_read == len(acc)
    assert report.repeated_times_merged == repeated
    assert report.rows == len(acc) - repeated == len(df)
    assert report.fixes.poor_accuracy == poor and report.fixes.no_value == 0
    assert report.fixes.repeated_times_merged == loc_repeated
    assert report.fixes.kept == len(loc) - poor - loc_repeated
    assert abs(report.rate_hz - 99.6) < 0.1  # median step 10.04 ms
    assert report.time_unit == "s" and report.time_unit_how == "header"
    v = report.vertical
    # the phone lay flat: gravity along z, 9.70 to 9.74 m/s^2 measured (9.699 on the q1_00 cut)
    mean = acc.iloc[:, 1:4].mean().to_numpy()
    assert np.allclose(v.gravity, mean, rtol=0, atol=2e-3)
    assert abs(v.gravity[2] - 9.72) < 0.05 and v.tilt_deg < 5.0 and not v.followed
    assert np.isclose(df["a1"].mean(), np.linalg.norm(mean), rtol=1e-3)
    assert {"time", "a1", "lat", "lon", "speed"} <= set(df.columns)
    rec = recording.condition(df, label="phyphox")
    assert rec.speed_source == "column speed" and rec.distance[-1] > 100


@pytest.mark.parametrize("run", RUNS)
def test_whole_exports_read_as_written(run, tmp_path):
    df, report = logger_files.read_recording(WHOLE / f"{run}.zip")
    with zipfile.ZipFile(WHOLE / f"{run}.zip") as z:
        z.extractall(tmp_path)
    acc = pd.read_csv(tmp_path / run / "Accelerometer.csv")
    loc = pd.read_csv(tmp_path / run / "Location.csv")
    check_phyphox(df, report, acc, loc)


@pytest.mark.parametrize("run", ("q1_00", "q2_01", "test_00"))
def test_repository_copies_read_and_zip_equals_folder(run, tmp_path):
    df, report = logger_files.read_recording(DATA / f"{run}.zip")
    with zipfile.ZipFile(DATA / f"{run}.zip") as z:
        z.extractall(tmp_path)
        acc = pd.read_csv(tmp_path / run / "Accelerometer.csv")
        loc = pd.read_csv(tmp_path / run / "Location.csv")
    check_phyphox(df, report, acc, loc)
    folder_df, folder_report = logger_files.read_recording(tmp_path / run)
    pd.testing.assert_frame_equal(df, folder_df)
    same = {"path": "", "files": ""}
    assert folder_report.as_dict() | same == report.as_dict() | same
    assert [Path(f).name for f in report.files] == list(folder_report.files)


def test_q2_01_counts_the_repeats_it_holds():
    _, report = logger_files.read_recording(DATA / "q2_01.zip")
    # two accelerometer rows repeat a time, and one good fix (pandas count in the helper)
    assert report.repeated_times_merged == 2 and report.fixes.repeated_times_merged == 1
    text = "\n".join(report.lines())
    assert "2 repeating a time merged" in text and "accuracy > 20 m" in text


# ----------------------------------------------------------------------------- synthetic


def rotation(axis, deg):
    """Rotation matrix about a unit axis (Rodrigues)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.radians(deg)
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def drive(n=20000, rate=100.0, seed=1):
    """Time, a vertical acceleration (m/s^2, world frame) and a horizontal one."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    vert = rng.normal(0, 0.8, n)
    horiz = 0.5 * np.sin(2 * np.pi * 0.05 * t) + rng.normal(0, 0.3, n)
    return t, vert, horiz


def phone_axes(vert, horiz, R):
    """Specific force in the phone frame: world (horiz, 0, g + vert), rotated by R^T."""
    world = np.stack([horiz, np.zeros_like(vert), recording_g() + vert], axis=1)
    return world @ R  # rows: R^T f


def recording_g():
    return 9.80665


def test_tilted_phone_vertical_is_gravity_direction(tmp_path):
    t, vert, horiz = drive()
    R = rotation([1, 1, 0], 30.0)  # the phone's z axis 30 degrees from the vertical
    xyz = phone_axes(vert, horiz, R)
    pd.DataFrame(
        {"time": t, "ax": xyz[:, 0], "ay": xyz[:, 1], "az": xyz[:, 2], "speed": 15.0}
    ).to_csv(tmp_path / "d.csv", index=False)
    df, report = logger_files.read_recording(tmp_path / "d.csv")
    assert report.format == "plain 3-axis" and not report.vertical.followed
    assert abs(report.vertical.tilt_deg - 30.0) < 0.2  # measured 0.01 deg off
    # a1 is g + the vertical acceleration; horizontal motion does not leak beyond 1 %
    err = df["a1"].to_numpy() - recording_g() - vert
    assert np.std(err) < 0.01 * np.std(vert)


def test_phone_that_turns_in_its_holder_is_followed(tmp_path):
    t, vert, horiz = drive(n=60000)
    angle = np.clip((t - 250) / 50, 0, 1) * 50.0  # turns 50 degrees between 250 s and 300 s
    R = np.stack([rotation([0, 1, 0], a) for a in np.unique(angle)])[
        np.unique(angle, return_inverse=True)[1]
    ]
    world = np.stack([horiz, np.zeros_like(vert), recording_g() + vert], axis=1)
    xyz = np.einsum("ni,nij->nj", world, R)  # R^T f for each sample
    pd.DataFrame(
        {"time": t, "ax": xyz[:, 0], "ay": xyz[:, 1], "az": xyz[:, 2], "speed": 15.0}
    ).to_csv(tmp_path / "d.csv", index=False)
    df, report = logger_files.read_recording(tmp_path / "d.csv")
    fixed, fixed_report = logger_files.read_recording(tmp_path / "d.csv", follow_tilt=False)
    assert report.vertical.followed and report.vertical.drift_deg > 20
    e_follow = np.std(df["a1"] - recording_g() - vert)
    e_fixed = np.std(fixed["a1"] - recording_g() - vert)
    # followed: 0.02 of the vertical's std measured; fixed: 0.3
    assert e_follow < 0.05 * np.std(vert) < e_fixed


# ----------------------------------------------------------------------------- quirks


def small_drive(n=3000, rate=100.0, seed=2):
    """A plain roadest table at a uniform rate: time (s), a1 (m/s^2), speed (m/s)."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame(
        {"time": np.arange(n) / rate, "a1": 9.81 + rng.normal(0, 0.5, n), "speed": 12.0}
    )


def test_semicolon_decimal_comma_and_upper_case_headers(tmp_path):
    ref = small_drive()
    text = ref.rename(columns={"time": "TIME (s)", "a1": "A1", "speed": "SPEED (km/h)"})
    text["SPEED (km/h)"] = 43.2
    text.to_csv(tmp_path / "d.csv", sep=";", decimal=",", index=False)
    df, report = logger_files.read_recording(tmp_path / "d.csv")
    assert (report.delimiter, report.decimal, report.dialect_how) == (";", ",", "detected")
    assert report.format == "roadest" and report.time_unit_how == "header"
    assert np.allclose(df["time"], ref["time"]) and np.allclose(df["a1"], ref["a1"])
    assert np.allclose(df["speed"], 12.0)  # 43.2 km/h


def test_tab_separated_axes_in_g(tmp_path):
    t, vert, horiz = drive(n=3000)
    xyz = phone_axes(vert, horiz, np.eye(3)) / recording_g()
    pd.DataFrame({"t": t, "gFx": xyz[:, 0], "gFy": xyz[:, 1], "gFz": xyz[:, 2]}).to_csv(
        tmp_path / "d.txt", sep="\t", index=False
    )
    df, report = logger_files.read_recording(tmp_path / "d.txt")
    assert report.delimiter == "\t" and report.accel_unit == "g"
    # the mean horizontal acceleration (0.1 m/s^2) tilts the mean vertical by 0.6 degrees
    assert np.std(df["a1"] - recording_g() - vert) < 0.01 * np.std(vert)


@pytest.mark.parametrize("unit,factor", [("ms", 1e3), ("us", 1e6), ("ns", 1e9)])
def test_time_units_from_the_median_step(tmp_path, unit, factor):
    ref = small_drive()
    raw = ref.assign(time=np.round(ref["time"] * factor).astype(np.int64))
    raw.to_csv(tmp_path / "d.csv", index=False)
    df, report = logger_files.read_recording(tmp_path / "d.csv")
    assert (report.time_unit, report.time_unit_how, report.epoch) == (unit, "median step", False)
    assert np.allclose(df["time"], ref["time"], atol=1e-9)
    stated, r2 = logger_files.read_recording(tmp_path / "d.csv", time_unit="s")
    assert r2.time_unit_how == "stated" and stated["time"].iloc[-1] == pytest.approx(
        ref["time"].iloc[-1] * factor
    )


def test_epoch_nanoseconds_made_relative(tmp_path):
    ref = small_drive()
    start = 1_700_000_000_123_456_789  # 2023-11-14, epoch ns
    raw = ref.assign(time=start + np.round(ref["time"] * 1e9).astype(np.int64))
    raw.to_csv(tmp_path / "d.csv", index=False)
    df, report = logger_files.read_recording(tmp_path / "d.csv")
    assert report.time_unit == "ns" and report.epoch
    assert np.max(np.abs(df["time"] - ref["time"])) < 1e-9  # integers subtracted: exact


def test_repeated_times_merged_to_their_mean(tmp_path):
    ref = small_drive(n=400)
    dup = pd.concat([ref, ref.iloc[[10, 50, 50]].assign(a1=[1.0, 2.0, 3.0])]).sort_values(
        "time", kind="stable"
    )
    dup.to_csv(tmp_path / "d.csv", index=False)
    df, report = logger_files.read_recording(tmp_path / "d.csv")
    assert report.repeated_times_merged == 3 and len(df) == 400
    assert df["a1"].iloc[10] == pytest.approx((ref["a1"].iloc[10] + 1.0) / 2)
    assert df["a1"].iloc[50] == pytest.approx((ref["a1"].iloc[50] + 5.0) / 3)


@pytest.mark.parametrize(
    "content,expected",
    [
        ("time,a1\n0,1\n0.01,2\n0.005,3\n0.02,4\n", "time goes backwards at row 2"),
        ("time,speed\n0,1\n0.01,2\n0.02,3\n", "no acceleration: give a1"),
        ("a1,speed\n1,1\n2,2\n3,3\n", "no time ("),
        ("", "is empty"),
        ("time,a1\n", "no data rows"),
        ("time,a1\n0,1\n0.1,2\n0.2,3\n", "cannot tell the time unit"),  # 10 Hz or 10 kHz
        ("time,ax,ay\n0,1,2\n0.01,1,2\n0.02,1,2\n", "but not z"),
        ("time,ax,ay,az\n0,0,0,0.1\n0.01,0,0,0.1\n0.02,0,0.1,0\n", "gravity is not in these axes"),
    ],
)
def test_bad_files_give_one_clear_line(tmp_path, content, expected):
    path = tmp_path / "d.csv"
    path.write_text(content)
    with pytest.raises(RecordingError) as err:
        logger_files.read_recording(path)
    message = str(err.value)
    assert expected in message and "\n" not in message


def test_binary_and_missing_files(tmp_path):
    path = tmp_path / "d.csv"
    path.write_bytes(b"PK\x03\x04\x00\x00binary\x00junk")
    with pytest.raises(RecordingError, match="not a CSV text file"):
        logger_files.read_recording(path)
    with pytest.raises(RecordingError, match="does not exist"):
        logger_files.read_recording(tmp_path / "nope.csv")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RecordingError, match="holds no accelerometer export"):
        logger_files.read_recording(tmp_path / "empty")
    assert issubclass(RecordingError, ValueError)


def test_phyphox_linear_acceleration_needs_a_stated_vertical(tmp_path):
    t, vert, _ = drive(n=3000)
    folder = tmp_path / "lin"
    folder.mkdir()
    lin = pd.DataFrame(
        {
            "Time (s)": t,
            "Linear Acceleration x (m/s^2)": 0.0,
            "Linear Acceleration y (m/s^2)": 0.0,
            "Linear Acceleration z (m/s^2)": vert,
            "Absolute acceleration (m/s^2)": np.abs(vert),
        }
    )
    lin.to_csv(folder / "Linear Acceleration.csv", index=False)
    with pytest.raises(RecordingError, match="vertical='z'"):
        logger_files.read_recording(folder)
    df, report = logger_files.read_recording(folder, vertical="z")
    assert report.acceleration == "without gravity" and report.vertical.method == "stated axis z"
    assert np.allclose(df["a1"], vert) and report.speed_source.startswith("none")


# ----------------------------------------------------------------------------- Sensor Logger


def write_sensor_logger(folder: Path, *, ios: bool, with_total: bool, seed=3):
    """A Sensor Logger export written by this test in the documented format (UNITS.md):
    ``time`` epoch ns, ``seconds_elapsed`` s, columns ``z, y, x`` in m/s^2; Location.csv
    with ``horizontalAccuracy`` and ``speed`` (negative: invalid)."""
    folder.mkdir(parents=True)
    t, vert, horiz = drive(n=6000, seed=seed)
    start = 1_698_501_144_401_773_000
    ns = start + np.round(t * 1e9).astype(np.int64)
    R = rotation([1, 0, 0], 20.0)
    total = phone_axes(vert, horiz, R)
    grav = phone_axes(np.zeros_like(vert), np.zeros_like(vert), R)
    sign = -1.0 if ios else 1.0  # iOS: inertial force, every axis (and gravity) negated

    def frame(v):
        return pd.DataFrame(
            {
                "time": ns,
                "seconds_elapsed": t,
                "z": sign * v[:, 2],
                "y": sign * v[:, 1],
                "x": sign * v[:, 0],
            }
        )

    if with_total:
        frame(total).to_csv(folder / "TotalAcceleration.csv", index=False)
    frame(total - grav).to_csv(folder / "Accelerometer.csv", index=False)
    frame(grav).to_csv(folder / "Gravity.csv", index=False)
    tf = np.arange(0.5, 60, 1.0)
    lat = 47.69 + 1e-4 * tf
    loc = pd.DataFrame(
        {
            "time": start + np.round(tf * 1e9).astype(np.int64),
            "seconds_elapsed": tf,
            "bearingAccuracy": 10.0,
            "speedAccuracy": 0.5,
            "verticalAccuracy": 4.0,
            "horizontalAccuracy": np.where(tf < 3, 150.0, 5.0),
            "speed": np.where(tf < 4, -1.0, 11.1),
            "bearing": 0.0,
            "altitude": 120.0,
            "longitude": 17.6,
            "latitude": lat,
        }
    )
    loc.to_csv(folder / "Location.csv", index=False)
    return t, vert


@pytest.mark.parametrize("ios,with_total", [(False, True), (True, False), (False, False)])
def test_sensor_logger_export(tmp_path, ios, with_total):
    t, vert = write_sensor_logger(tmp_path / "sl", ios=ios, with_total=with_total)
    shutil.make_archive(str(tmp_path / "sl"), "zip", tmp_path / "sl")
    df, report = logger_files.read_recording(tmp_path / "sl.zip")
    assert report.format == "sensor logger" and report.epoch and report.time_unit == "ns"
    assert np.allclose(df["time"], t, atol=1e-9)
    # upward acceleration positive on both platforms; gravity included only in TotalAcceleration
    offset = recording_g() if with_total else 0.0
    assert np.std(df["a1"] - offset - vert) < 0.01 * np.std(vert)
    assert abs(report.vertical.tilt_deg - 20.0) < 0.2
    assert report.fixes.poor_accuracy == 3 and report.fixes.kept == 57
    # fixes 3.5 s has no speed (-1): the first speed is 4.5 s after the start, within 5 s
    assert "GPS speed" in report.speed_source and np.allclose(df["speed"], 11.1)
    recording.condition(df)


# ----------------------------------------------------------------------------- properties


@settings(max_examples=40, deadline=None)
@given(
    rate=st.floats(50.0, 2000.0),
    unit=st.sampled_from(["s", "ms", "us", "ns"]),
    delimiter=st.sampled_from([",", ";", "\t"]),
    comma=st.booleans(),
    upper=st.booleans(),
)
def test_parser_reads_back_what_was_written(tmp_path_factory, rate, unit, delimiter, comma, upper):
    decimal = "," if comma and delimiter != "," else "."
    factor = {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}[unit]
    n = 200
    rng = np.random.default_rng(int(rate))
    t = np.arange(n) / rate
    a1 = rng.normal(9.8, 1.0, n)
    name = "TIME" if upper else "time"
    frame = pd.DataFrame(
        {name: np.round(t * factor, 6), "A1" if upper else "a1": a1, "speed": 10.0}
    )
    path = tmp_path_factory.mktemp("p") / "d.csv"
    frame.to_csv(path, sep=delimiter, decimal=decimal, index=False, float_format="%.12g")
    df, report = logger_files.read_recording(path)
    assert (report.delimiter, report.decimal, report.time_unit) == (delimiter, decimal, unit)
    assert np.allclose(df["time"], t, rtol=1e-9, atol=1e-6 / factor + 1e-12)
    assert np.allclose(df["a1"], a1, rtol=1e-11)


def test_a_position_jump_is_found_against_the_meridian_arc():
    """Fixes 1 s apart driving north at 10 m/s, with the track shifted 200 m north after
    the fourth: one jump, its distance the meridian arc (a (1 - e^2) / (1 - e^2 sin^2)^1.5
    per radian, WGS84) and 10 m covered; a car at that speed with 8 m of scatter, none."""
    from roadest.logger_files import _fixes

    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    lat0 = 47.67
    m = a * (1 - e2) / (1 - e2 * np.sin(np.radians(lat0)) ** 2) ** 1.5  # m per radian
    north = 10.0 * np.arange(10.0) + np.where(np.arange(10) >= 4, 200.0, 0.0)
    fixes = {
        "time": np.arange(10.0),
        "lat": lat0 + np.degrees(north / m),
        "lon": np.full(10, 17.66),
        "speed": np.full(10, 10.0),
    }
    ((t0, apart, covered),) = _fixes.position_jumps(fixes)
    assert t0 == 3.0 and covered == pytest.approx(10.0)
    assert apart == pytest.approx(210.0, rel=1e-4)
    scatter = np.random.default_rng(1).uniform(-8.0, 8.0, 10)
    fixes["lat"] = lat0 + np.degrees((10.0 * np.arange(10.0) + scatter) / m)
    assert _fixes.position_jumps(fixes) == ()


def test_q2_01s_position_jump_is_reported():
    """q2_01 loses and finds its lock once (a 65 m fix, then 16 to 48 m ones): its kept fixes
    jump 211 m in 2.5 s where the GPS speed covers 27 m; said in the text and the JSON."""
    _, report = logger_files.read_recording(DATA / "q2_01.zip")
    ((t0, apart, covered),) = report.fixes.jumps
    assert t0 == pytest.approx(95.38, abs=0.01)
    assert apart == pytest.approx(211.2, abs=0.5) and covered == pytest.approx(26.8, abs=0.5)
    assert any("position jumps 211 m at t = 95.4 s" in line for line in report.lines())
    assert report.as_dict()["fixes"]["jumps"] == [list(report.fixes.jumps[0])]
