"""Two real drives over the same streets: the same direction on two occasions agrees far better
than the two directions do, per 100 m section of the survey built from their own tracks.

``q3_00`` and ``q3_02`` (tests/data/phyphox-gyor-whole, as the app wrote them) drive the same
1.2 km in the same direction; ``q3_02`` also drives it back. There is no true road here: what
must hold anyway is that a section's IRI repeats in its own direction (the same wheel path),
and that the other direction (another wheel path, another lane) differs more. ``q3_02``'s GPS
jumps three times (0.45 to 0.99 km in 4.5 to 6.8 s); the drive is read with those bridged.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from roadest import conditioning, drive, logger_files, recording, vehicle
from roadest.geo import wgs84_distance

WHOLE = Path(__file__).resolve().parent / "data" / "phyphox-gyor-whole"
SURVEY = """drives:
  - {path: "q3_*.zip", car: phone}
cars:
  phone: {calibration: null}
network: null
output: out
section_m: 100
tolerance_m: 15
"""


def test_the_gps_jumps_of_a_real_drive_are_bridged_and_flagged():
    """The reader reports q3_02's jumps against the GPS speed; conditioning bridges each at
    the speed around it, so no 100 m segment is driven faster than a car drives, and the
    segments across a jump are flagged."""
    df, report = logger_files.read_recording(WHOLE / "q3_02.zip")
    rec = recording.condition(df, label="q3_02")
    assert rec.speed_source == "positions"
    bridged = [j for j in rec.fixes.jumps if j[2] > 100]
    assert len(report.fixes.jumps) == len(bridged) == 3
    for (t0, dur, apart, length), (t_fix, got, _) in zip(bridged, report.fixes.jumps):
        assert abs(t0 - t_fix) < 0.1 and apart == pytest.approx(got, rel=0.01)  # seen twice
        assert apart / dur > conditioning.MAX_SPEED_M_S > length / dur
    # the raw path is 5.8 km long; bridged, the drive is 4.0 km
    f = rec.fixes
    raw = wgs84_distance(f.lat[:-1], f.lon[:-1], f.lat[1:], f.lon[1:]).sum()
    assert raw > 1.3 * rec.distance[-1]
    assert 3.5e3 < rec.distance[-1] < 4.5e3
    name = drive.default_estimator(rec.sensors)
    out = drive.drive_report(
        rec, name, vehicle.PAPER_CAR, label="q3_02", **drive.confined_options(name, rec.sensors)
    )
    speeds = [s["mean_speed_m_s"] for s in out.segments]
    assert max(speeds) < conditioning.MAX_SPEED_M_S / 2  # measured 16.2 m/s at most
    jumped = [s for s in out.segments if "positions jump" in (s["flag_reason"] or "")]
    assert 3 <= len(jumped) <= 6 and all(s["flag"] for s in jumped)  # measured 6
    assert sum("positions jump" in n for n in out.notes) == len(rec.fixes.jumps)


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    work = tmp_path_factory.mktemp("real_repeat")
    for run in ("q3_00", "q3_02"):
        shutil.copy(WHOLE / f"{run}.zip", work)
    (work / "survey.yaml").write_text(SURVEY)
    done = subprocess.run(
        [sys.executable, "-m", "roadest.cli", "survey", "survey.yaml", "--jobs", "2"],
        cwd=work, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    out = work / "out"
    matches = pd.concat(
        pd.read_parquet(out / "drives" / run / "matches.parquet").assign(drive=run)
        for run in ("q3_00", "q3_02")
    )
    return pd.read_csv(out / "sections.csv"), matches


@pytest.mark.slow
def test_the_same_direction_repeats_and_the_other_direction_differs(survey):
    table, matches = survey
    per = matches.groupby(["id", "direction", "drive"])["iri_m_per_km"].mean().unstack("drive")
    same = per.dropna()  # sections both drives passed in the same direction
    rel_same = (same["q3_00"] - same["q3_02"]).abs() / same.mean(axis=1)
    both = table.set_index(["id", "direction"])["iri_m_per_km"].unstack("direction").dropna()
    rel_opp = (both[1] - both[-1]).abs() / both.mean(axis=1)
    # measured: 11 sections in the same direction, 4.7 % mean (16.1 % worst), correlation
    # 0.95; 14 sections driven both ways, 17.1 % mean (41.4 % worst), correlation 0.50
    assert len(same) >= 8 and len(both) >= 10
    assert 100 * rel_same.mean() == pytest.approx(4.7, abs=1.5)
    assert 100 * rel_opp.mean() == pytest.approx(17.1, abs=4.0)
    assert rel_opp.mean() > 2.5 * rel_same.mean()
    assert np.corrcoef(same["q3_00"], same["q3_02"])[0, 1] > 0.85
    # the table reports them apart: the repeated sections rest on both drives in one direction
    two = table[table["passes"] == 2]
    assert len(two) == len(same) and (two["drives"] == 2).all()
    assert set(two["drive_ids"]) == {"q3_00,q3_02"}
