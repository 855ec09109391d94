"""The survey workflow (workflow/survey/): incremental reruns shown by dry-runs, bad input named
before any job runs, and the phyphox drives of tests/data run as a survey.

The dry-run tests lay the outputs of a finished survey (empty files, in the DAG's order, then
``snakemake --touch`` records them), change one input and list the jobs Snakemake would run.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from roadest import geo
from roadest.cli import main

ROOT = Path(__file__).resolve().parents[1]
SNAKEFILE = ROOT / "workflow" / "survey" / "Snakefile"
DATA = ROOT / "tests" / "data" / "phyphox-gyor"
WHOLE = ROOT / "tests" / "data" / "phyphox-gyor-whole"
GAIN = "kind: iri_gain\niri_gain: {g}\nspeed_range_m_s: [5, 25]\nestimator: wiener\n"
NETWORK = {
    "type": "FeatureCollection",
    "features": [
        {
            "type": "Feature",
            "properties": {"id": "s1"},
            "geometry": {
                "type": "LineString",
                "coordinates": [[17.7171, 47.706], [17.7167, 47.707]],
            },
        }
    ],
}
SECTIONS = [f"sections.{s}" for s in ("csv", "geojson", "gpkg", "html", "png", "json")]


def snakemake(work: Path, *args) -> str:
    cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-j1",
           "--config", f"survey={work / 'survey.yaml'}", *args]  # fmt: skip
    done = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout + done.stderr


def jobs(out: str) -> dict:
    """The dry-run's job counts per rule ({} when nothing is to be done)."""
    if "Nothing to be done" in out:
        return {}
    lines = out[out.index("Job stats:") :].splitlines()[3:]
    counts = {}
    for ln in lines:
        parts = ln.split()
        if not parts or parts[0] == "total":
            break
        counts[parts[0]] = int(parts[1])
    return counts


def write_config(work: Path, drives) -> None:
    lines = ["drives:"] + [f"  - {{path: {p}, car: {c}}}" for p, c in drives]
    lines += ["cars:", "  a: {calibration: gain.yaml}", "  b: {calibration: null}"]
    lines += ["network: net.geojson", "output: out", ""]
    (work / "survey.yaml").write_text("\n".join(lines))


@pytest.fixture()
def finished(tmp_path):
    """A survey of three drives (q1_00 and test_00 by car a, calibrated; q2_01 by car b) whose
    outputs all exist and are recorded as up to date."""
    for run in ("q1_00", "q2_01", "test_00"):
        shutil.copy(DATA / f"{run}.zip", tmp_path)
    (tmp_path / "gain.yaml").write_text(GAIN.format(g=1.1))
    (tmp_path / "net.geojson").write_text(json.dumps(NETWORK))
    write_config(tmp_path, [("q1_00.zip", "a"), ("test_00.zip", "a"), ("q2_01.zip", "b")])
    out = tmp_path / "out"
    t = 1.0e9
    for name in ("q1_00.zip", "q2_01.zip", "test_00.zip", "gain.yaml", "net.geojson"):
        os.utime(tmp_path / name, (t, t))
    for stage in ("profile", "segments", "matches"):
        for run in ("q1_00", "q2_01", "test_00"):
            t += 1
            p = out / "drives" / run / f"{stage}.parquet"
            p.parent.mkdir(parents=True, exist_ok=True)
            p.touch()
            os.utime(p, (t, t))
    for name in SECTIONS:
        t += 1
        (out / name).touch()
        os.utime(out / name, (t, t))
    snakemake(tmp_path, "--touch")
    return tmp_path


@pytest.mark.slow
def test_nothing_to_do_then_adding_a_drive_reruns_its_stages_and_the_aggregation(finished):
    assert jobs(snakemake(finished, "-n")) == {}
    shutil.copy(DATA / "q1_00.zip", finished / "q1_again.zip")
    write_config(finished, [("q1_00.zip", "a"), ("test_00.zip", "a"), ("q2_01.zip", "b"),
                            ("q1_again.zip", "b")])  # fmt: skip
    out = snakemake(finished, "-n")
    assert jobs(out) == {"profile": 1, "segments": 1, "matches": 1, "aggregate": 1, "all": 1}
    assert "output: drives/q1_again/profile.parquet" in out and "output: drives/q1_00/" not in out


@pytest.mark.slow
def test_a_new_calibration_reruns_that_cars_drives_only(finished):
    (finished / "gain.yaml").write_text(GAIN.format(g=1.2))
    out = snakemake(finished, "-n")
    assert jobs(out) == {"profile": 2, "segments": 2, "matches": 2, "aggregate": 1, "all": 1}
    assert "output: drives/q2_01/" not in out  # car b's drive


@pytest.mark.slow
def test_a_changed_network_reruns_matching_and_aggregation_not_estimates(finished):
    NETWORK["features"][0]["properties"]["id"] = "s2"
    (finished / "net.geojson").write_text(json.dumps(NETWORK))
    NETWORK["features"][0]["properties"]["id"] = "s1"
    assert jobs(snakemake(finished, "-n")) == {"matches": 3, "aggregate": 1, "all": 1}


def test_roadest_survey_names_bad_input_and_starts_no_job(tmp_path, capsys):
    shutil.copy(DATA / "test_00.zip", tmp_path)
    write_config(tmp_path, [("test_00.zip", "a")])  # gain.yaml and net.geojson are missing
    status = main(["survey", str(tmp_path / "survey.yaml")])
    err = capsys.readouterr().err
    assert status == 1 and "cars/a/calibration: gain.yaml does not exist" in err
    assert not (tmp_path / "out").exists()
    (tmp_path / "gain.yaml").write_text(GAIN.format(g=1.1))
    (tmp_path / "net.geojson").write_text('{"type": "FeatureCollection", "features": [{"type": '
        '"Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": '
        '[[17.6, 47.6], [17.7, 47.7]]}}]}')  # fmt: skip
    status = main(["survey", str(tmp_path / "survey.yaml")])
    err = capsys.readouterr().err
    assert status == 1 and "need an 'id'" in err and not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def phyphox_survey(tmp_path_factory):
    """``roadest survey`` on the three phyphox drives, the network built from their tracks."""
    work = tmp_path_factory.mktemp("phyphox-survey")
    (work / "survey.yaml").write_text(
        f"drives:\n  - path: {DATA}/*.zip\n    car: phone\ncars:\n  phone: {{calibration: null}}\n"
        "output: out\n"
    )
    assert main(["survey", str(work / "survey.yaml"), "-j", "2"]) == 0
    out = work / "out"
    return out, pd.read_csv(out / "sections.csv"), json.loads((out / "sections.json").read_text())


@pytest.mark.slow
def test_phyphox_survey_writes_every_output(phyphox_survey):
    out, table, summary = phyphox_survey
    for name in SECTIONS + ["network.gpkg"]:
        assert (out / name).stat().st_size > 0
    for run in ("q1_00", "q2_01", "test_00"):
        for stage in ("profile", "segments", "matches"):
            assert (out / "drives" / run / f"{stage}.parquet").is_file()
    assert summary["drives_touching_no_section"] == []
    assert set(table["direction"]) == {1, -1}
    assert table["flag_reason"].str.contains("uncalibrated").sum() == (table["passes"] > 0).sum()


@pytest.mark.slow
def test_phyphox_survey_good_route_smoother_than_damaged(phyphox_survey):
    _, table, _ = phyphox_survey
    driven = table[table["passes"] > 0]
    by_drive = driven.groupby("drive_ids")["iri_m_per_km"].median()
    # q1 (the author's best surface) against q2 (significant damage): measured medians
    # 1.0 and 3.0 m/km
    assert by_drive["q1_00"] < 0.6 * by_drive["q2_01"]


@pytest.mark.slow
def test_phyphox_survey_directions_reported_apart(phyphox_survey):
    out, table, summary = phyphox_survey
    m = pd.read_parquet(out / "drives" / "q1_00" / "matches.parquet")
    both = table[table["passes"] > 0].groupby("id")["direction"].nunique()
    both = both[both == 2].index
    assert len(both) >= 10  # q1_00's street out and back, q2_01's route: measured 31 sections
    for sid in [s for s in both if s in set(m["id"])][:5]:
        for d in (1, -1):
            rec = table[(table["id"] == sid) & (table["direction"] == d)].iloc[0]
            rows = m[(m["id"] == sid) & (m["direction"] == d)]
            w = rows["end_m"] - rows["start_m"]
            # the record of a direction is that direction's pass, not a mean over both
            want = (rows["iri_m_per_km"] * w).sum() / w.sum()
            assert rec["iri_m_per_km"] == pytest.approx(want, rel=1e-8)
    # measured: opposite directions differ by 19.9 % per section (31 sections); no street
    # in tests/data is driven twice in one direction
    assert summary["opposite_sections"] == len(both)
    assert 5.0 < summary["opposite_mad_pct"] < 40.0
    assert summary["same_direction_records"] == 0
    # no repeated pass: the interval's per-pass model is the 8 % prior alone
    assert summary["pass_rel_sd"] == pytest.approx(0.08) and summary["pass_rel_sd_df"] == 2


@pytest.mark.slow
def test_a_drive_added_to_a_built_network_rematches_only_the_drives_its_sections_touch(
    phyphox_survey, tmp_path
):
    """The whole q1_00 export, added last to the phyphox survey (network built from the
    tracks), drives q1_00's street and beyond its ends: it appends sections, the others keep
    their ids and geometry, and it re-matches itself and q1_00, not q2_01 or test_00."""
    src, _, _ = phyphox_survey
    out = tmp_path / "out"
    shutil.copytree(src, out)  # the finished survey, with Snakemake's records of it
    shutil.copy(WHOLE / "q1_00.zip", tmp_path / "q1_whole.zip")
    (tmp_path / "survey.yaml").write_text(
        f"drives:\n  - path: {DATA}/*.zip\n    car: phone\n  - path: q1_whole.zip\n    car: phone\n"
        "cars:\n  phone: {calibration: null}\noutput: out\n"
    )
    before = geo.read_network(out / "network.gpkg")
    near_before = json.loads((out / "network-near.json").read_text())["near"]
    # the new drive's profile and the network stage; then the DAG knows the digests
    assert jobs(snakemake(tmp_path, "--until", "network")) == {"profile": 1, "network": 1}
    after = geo.read_network(out / "network.gpkg")
    assert len(after) > len(before)  # measured: 52 sections, then 96
    kept = after.iloc[: len(before)]
    assert list(kept["id"]) == list(before["id"])
    assert all(a.equals_exact(b, 1e-12) for a, b in zip(kept.geometry, before.geometry))
    near = json.loads((out / "network-near.json").read_text())["near"]
    assert [d for d in near_before if near[d] != near_before[d]] == ["q1_00"]
    dry = snakemake(tmp_path, "-n")
    assert jobs(dry) == {"segments": 1, "matches": 2, "aggregate": 1, "all": 1}
    assert "output: drives/q1_00/matches.parquet" in dry
    for d in ("q2_01", "test_00"):
        assert f"output: drives/{d}/matches.parquet" not in dry
