"""The benchmarks' package (benchmarks/roadest_bench/, ``make bench``): the readers of a run's
results/ (benchmark files, job records, artifacts) and of the exit hook's process records,
checked on small files written here with known values; the scale overlay against the
workflow's own config checks and cell list; and the README rendered from a report of those
files."""

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from roadest import artifact_files, config
from roadest.study import design

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from roadest_bench import analysis, cli_timings, proclog, readme, results, runner, scale  # noqa: E402
from roadest_bench import imports as bench_imports  # noqa: E402
from roadest_bench import machine as bench_machine  # noqa: E402
from roadest_bench import settings as bench_settings  # noqa: E402
from roadest_bench import study as bench_study  # noqa: E402
from roadest_bench.readme import cli as readme_cli  # noqa: E402
from roadest_bench.readme import parts as readme_parts  # noqa: E402

HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
CELL = "road~C/cond~{cond}/param~mkc/var~60/speed~54/snr~9.5"
PAPER = "estimates/" + CELL.format(cond="paper") + "/shard~0"
EVENTS = "estimates/" + CELL.format(cond="events") + "/shard~0"
T0 = 1.7e9  # s since the epoch: the file times written here


def _tsv(path: Path, s: float, rss, cpu) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + f"{s}\t0:00:0{int(s)}\t{rss}\t1\t1\t1\t0\t0\t50\t{cpu}\n")


def _estimator(results_: Path, cell: str, name: str, cpu: float, rows: int, steps: int, t: float):
    """An estimates artifact, its examples artifact and the scoring's CPU in an errors
    artifact beside them; the estimates modified at ``t``."""
    rel = f"{cell}/estimator~{name}/shard~0.parquet"
    meta = {"stage": "estimates", "compute_cpu_s": cpu, "speed_kmh": 54.0, "dt": 1e-3}
    frame = {"sample": np.arange(rows), "shard": np.zeros(rows, int)}
    path = results_ / "data" / "estimates" / rel
    artifact_files.write_artifact(frame, str(path), meta)
    artifact_files.write_artifact(
        {"sample": np.arange(1)},
        str(results_ / "data" / "examples" / rel),
        {**meta, "stage": "examples"},
        series={"road": np.zeros((1, steps))},
    )
    errors = {  # the columns an errors artifact must hold, blank
        k: np.full(rows, "x") if pa.types.is_string(t) else np.zeros(rows, t.to_pandas_dtype())
        for k, t in artifact_files.ERRORS_COLUMNS.items()
    }
    errors_meta = {"stage": "errors", "scoring_cpu_s": cpu / 4}
    artifact_files.write_artifact(errors, str(results_ / "data" / "errors" / rel), errors_meta)
    os.utime(path, (t, t))


def _record(results_: Path, job: str, end: float, wall: float, startup: float, **parts) -> Path:
    """A job record as roadest.study.adapter.logged writes it, modified at ``end``."""
    path = results_ / "logs" / f"{job}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = job.split("/")[0]
    rec = {"stage": stage, "wildcards": {"road": "C"}, "startup_cpu_s": startup, "wall_s": wall,
           "cpu_s": startup + sum(parts.values()), "parts_cpu_s": parts}  # fmt: skip
    path.write_text(json.dumps(rec))
    os.utime(path, (end, end))
    return path


@pytest.fixture
def results_dir(tmp_path):
    """A small results/ tree: two estimates jobs (paper, events), a roads job, tables. The
    events job's last run (T0 + 100 to T0 + 108 s) computed ica only: wiener's artifact is an
    older run's (T0). The paper job has no record (an older workflow's run)."""
    r = tmp_path / "results"
    paper, events = CELL.format(cond="paper"), CELL.format(cond="events")
    _tsv(r / "benchmarks" / "estimates" / f"{paper}/shard~0.tsv", 9.0, 300.5, 7.25)
    _tsv(r / "benchmarks" / "estimates" / f"{events}/shard~0.tsv", 8.0, 410.0, 5.5)
    _tsv(r / "benchmarks" / "roads" / "road~C/cond~events/shard~0.tsv", 2.0, 120.0, 1.5)
    _tsv(r / "benchmarks" / "tables.tsv", 1.0, "NA", "NA")
    _estimator(r, paper, "wiener", 0.25, 10, 3000, T0)
    _estimator(r, paper, "ica", 4.0, 10, 3000, T0)
    _estimator(r, events, "wiener", 0.5, 10, 3000, T0)
    _estimator(r, events, "ica", 3.0, 10, 3000, T0 + 107.0)
    parts = {"reading": 0.5, "truth_bandpass": 0.25, "estimating": 3.0, "scoring": 1.0,
             "writing": 0.125}  # fmt: skip
    _record(r, EVENTS, T0 + 108.0, 8.0, 1.25, **parts)
    _record(r, "roads/road~C/cond~events/shard~0", T0 + 50.0, 1.0, 0.5)
    _record(r, "tables", T0 + 200.0, 0.5, 0.75)
    (r / "logs" / "tables.log").write_text("a log's text is never read\n")
    return r


def test_path_keys_and_job_key():
    assert results.path_keys(["estimates", "road~C", "snr~9.5", "shard~0"]) == {
        "road": "C",
        "snr": "9.5",
        "shard": "0",
    }
    assert (
        results.job_key("estimates/road~C/snr~9.5/shard~0.tsv")
        == "estimates/road~C/snr~9.5/shard~0"
    )
    assert results.job_key("tables.json") == "tables"


def test_read_benchmarks(results_dir):
    b = results.read_benchmarks(results_dir)
    assert sorted(b["rule"]) == ["estimates", "estimates", "roads", "tables"]
    assert b.loc[PAPER, "cpu_time"] == 7.25 and b.loc[PAPER, "max_rss"] == 300.5
    assert b.loc[PAPER, "cond"] == "paper" and b.loc["tables", "cond"] == ""
    assert np.isnan(b.loc["tables", "cpu_time"])  # NA: not measured
    with pytest.raises(ValueError, match="no benchmark files"):
        results.read_benchmarks(results_dir / "nowhere")


def test_job_records_are_read_as_data(results_dir, tmp_path):
    """The records' numbers as written; NaN for the parts a stage does not give; the file's
    time as the job's end; a file that is not a record is one clear error."""
    rec = results.read_job_records(results_dir)
    assert sorted(rec.index) == sorted([EVENTS, "roads/road~C/cond~events/shard~0", "tables"])
    assert list(rec.columns) == list(results.RECORD_COLUMNS)
    ev = rec.loc[EVENTS]
    assert (ev["stage"], ev["startup_cpu_s"], ev["wall_s"]) == ("estimates", 1.25, 8.0)
    assert ev["cpu_s"] == pytest.approx(1.25 + 4.875)
    assert [ev[k] for k in results.PART_NAMES] == [0.5, 0.25, 3.0, 1.0, 0.125]
    assert ev["end"] == pytest.approx(T0 + 108.0)
    assert rec.loc["tables", "startup_cpu_s"] == 0.75 and np.isnan(rec.loc["tables", "scoring"])
    bad = tmp_path / "bad.json"
    bad.write_text('{"stage": "roads"}')
    with pytest.raises(ValueError, match="needs the keys stage, startup_cpu_s, wall_s, cpu_s"):
        results.job_record(bad)
    bad.write_text("start roads: {}")
    with pytest.raises(ValueError, match="invalid JSON"):
        results.job_record(bad)
    assert results.read_job_records(tmp_path / "nowhere").empty


def test_computed_estimators_by_the_artifacts_times(results_dir):
    arts = results.read_estimate_artifacts(results_dir)
    assert len(arts) == 4 and set(arts["steps"]) == {3000} and set(arts["rows"]) == {10}
    assert arts["scoring_cpu_s"].tolist() == pytest.approx(arts["compute_cpu_s"] / 4)
    computed = results.computed_estimators(arts, results.read_job_records(results_dir))
    # the events job began at T0 + 108 - 8 s: ica (T0 + 107) is its own, wiener (T0) older
    assert computed == {EVENTS: ["ica"]}  # the paper job has no record: left out


def test_an_extra_estimators_artifacts_are_not_the_estimates_jobs():
    """calibrated's artifact lies under the estimates job's key (its path without
    ``estimator~``), but rule estimates_extra made it: not counted in the estimates job."""
    extra_job = "estimates_extra/" + CELL.format(cond="paper") + "/estimator~calibrated/shard~0"
    bench = pd.DataFrame(
        {"rule": ["estimates", "estimates_extra"], "cond": ["paper"] * 2, "cpu_time": [6.0, 40.0]},
        index=[PAPER, extra_job],
    )
    arts = pd.DataFrame(
        {"job": [PAPER] * 2, "estimator": ["wiener", "calibrated"], "compute_cpu_s": [1.0, 35.0],
         "scoring_cpu_s": [0.5, 0.25], "rows": [10, 10], "steps": [3000, 3000]}
    )  # fmt: skip
    assert analysis.extra_estimators(bench) == {PAPER: {"calibrated"}}
    jobs = analysis.estimates_jobs(bench, arts)
    assert jobs.loc[PAPER, "computed"] == "wiener" and jobs.loc[PAPER, "overhead_s"] == 4.5


def test_estimates_jobs_overhead(results_dir):
    b = results.read_benchmarks(results_dir)
    arts = results.read_estimate_artifacts(results_dir)
    computed = results.computed_estimators(arts, results.read_job_records(results_dir))
    jobs = analysis.estimates_jobs(b, arts, computed, exact_cpu={PAPER: 8.0})
    # no record for the paper job: every estimator it wrote counts
    assert jobs.loc[PAPER, "compute_s"] == pytest.approx(4.25)
    assert jobs.loc[PAPER, "scoring_s"] == pytest.approx(4.25 / 4)
    assert jobs.loc[PAPER, "overhead_s"] == pytest.approx(7.25 - 4.25 - 4.25 / 4)
    # the events job computed ica only: wiener's artifact is an older run's
    assert jobs.loc[EVENTS, "computed"] == "ica"
    assert jobs.loc[EVENTS, "overhead_s"] == pytest.approx(5.5 - 3.0 - 3.0 / 4)
    assert jobs.loc[PAPER, "cpu_exact"] == 8.0 and np.isnan(jobs.loc[EVENTS, "cpu_exact"])
    # per-sample figures: 1 ms (ica) x 10 samples x 3000 / 1500 steps = 0.02 s
    model = analysis.modelled_compute(jobs, {"ica": 1.0, "wiener": 0.5}, 1500)
    assert model[EVENTS] == pytest.approx(1e-3 * 10 * 2)
    assert model[PAPER] == pytest.approx(1.5e-3 * 10 * 2)
    with pytest.raises(ValueError, match="ref_steps"):
        analysis.modelled_compute(jobs, {}, 0)


def test_realism_share_and_stages(results_dir):
    b = results.read_benchmarks(results_dir)
    r = analysis.realism_share(b)
    assert (r["realism_jobs"], r["rest_jobs"]) == (2, 2)
    assert r["realism_s"] == pytest.approx(5.5 + 1.5) and r["rest_s"] == pytest.approx(7.25)
    assert r["share"] == pytest.approx(7.0 / 7.25)
    st = analysis.stage_table(b)
    assert st.loc["estimates", "jobs"] == 2 and st.loc["estimates", "cpu_s"] == 12.75
    assert st.loc["estimates", "max_rss_mb"] == 410.0


def _proc(pid, ppid, cpu, kids, rss, rule, log, reaped):
    return {"pid": pid, "ppid": ppid, "cpu_s": cpu, "children_cpu_s": kids, "maxrss_mb": rss,
            "rule": rule, "log": log, "reaped": reaped}  # fmt: skip


def test_read_proclog_and_job_cpu(tmp_path):
    log = "results/logs/estimates/road~C/shard~0.log"
    rows = [
        _proc(100, 1, 2.0, 9.0, 90.0, None, [], {"200": 3.0, "300": 1.25, "400": 0.5}),
        # a job's Python started by a shell (pid 200) that Snakemake reaped
        _proc(201, 200, 2.5, 0.0, 300.0, "estimates", [log], {}),
        # a job's Python that Snakemake started and reaped itself
        _proc(300, 100, 1.0, 0.0, 100.0, "tables", ["results/logs/tables.log"], {}),
        # a job whose process was not reaped by the main process: its own figure
        _proc(500, 7, 0.75, 0.25, 100.0, "roads", ["results/logs/roads/road~C/shard~0.log"], {}),
    ]
    path = tmp_path / "proc.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    proc = proclog.read_proclog(path)
    assert list(proc["job"]) == ["", "estimates/road~C/shard~0", "tables", "roads/road~C/shard~0"]
    assert proclog.reaped_by(proc, 100) == {200: 3.0, 300: 1.25, 400: 0.5}
    assert proclog.job_cpu(proc, 100) == {
        "estimates/road~C/shard~0": 3.0,
        "tables": 1.25,
        "roads/road~C/shard~0": 1.0,
    }
    assert proclog.read_proclog(tmp_path / "absent.jsonl").empty


@pytest.mark.parametrize("end", ["", "import os, sys\nsys.stdout.flush()\nos._exit(0)\n"])
def test_hook_records_the_reaped_childs_cpu(tmp_path, end):
    """The hook's os.waitpid wrapper records a child's CPU as the OS accounts it: checked
    against the CPU time the child measures for itself; a child that ends by ``os._exit``
    (as the jobs' adapters do) records itself too."""
    hook = tmp_path / "hook"
    hook.mkdir()
    shutil.copy2(bench_settings.HOOK, hook / "sitecustomize.py")
    child = "import time\nblock = bytearray(80 * 2**20)\n"  # 80 MB, touched (zeroed)
    child += "t = time.process_time()\nwhile time.process_time() - t < 0.2: pass\n"
    child += "print(time.process_time())\n" + end
    parent = textwrap.dedent(f"""
        import subprocess, sys
        out = subprocess.run([sys.executable, "-c", {child!r}], capture_output=True, text=True)
        print(out.stdout.strip())
    """)
    log = tmp_path / "proc.jsonl"
    env = {**os.environ, "PYTHONPATH": str(hook), bench_settings.PROCLOG_VAR: str(log)}
    out = subprocess.run(
        [sys.executable, "-c", parent], env=env, capture_output=True, text=True, check=True
    )
    own = float(out.stdout.split()[-1])  # the child's process_time before its exit
    proc = proclog.read_proclog(log)
    assert len(proc) == 2
    top = proc[proc["ppid"] == os.getpid()].iloc[0]
    (cpu,) = top["reaped"].values()
    assert own <= cpu <= own + 0.5  # plus the child's interpreter exit
    low = proc[proc["ppid"] != os.getpid()].iloc[0]  # the child's own record
    assert 80 <= low["maxrss_mb"] <= 80 + 100  # its peak: the block and the interpreter


def test_scratch_copy_holds_the_hook(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "COPY", ("pyproject.toml",))
    dest = runner.copy_project(tmp_path / "copy")
    assert (
        dest / ".bench-hook" / "sitecustomize.py"
    ).read_bytes() == bench_settings.HOOK.read_bytes()
    assert (dest / "pyproject.toml").is_file()


def test_scale_overlay_gives_the_reduced_cells():
    base = config.read_yaml(ROOT / "config" / "config.yaml")
    conditions = ["paper", *list(base["conditions"])[:1]]
    overlay = scale.scale_overlay(base, conditions, 2000, 500, road_length_m=520)
    cfg = config.validate(config.merge(base, overlay))
    cells = design.cells(cfg)
    assert sorted(c.condition for c in cells) == sorted(conditions)
    assert {(c.road_class, c.param, c.var_pct, c.speed_kmh, c.snr_db) for c in cells} == {
        ("C", "mkc", 60.0, 54.0, 9.5)
    }
    assert design.n_shards(cfg.n_samples, cfg.shard_size) == 4 and cfg.road_length_m == 520
    with pytest.raises(ValueError, match="not conditions"):
        scale.scale_overlay(base, ["paper", "no_such"], 500, 500)


def test_growth_and_linearity():
    assert analysis.growth({140: 2.0, 560: 8.0, 2240: 40.0}) == {140: 1.0, 560: 4.0, 2240: 20.0}
    assert analysis.is_linear(4.4, 4.0) and not analysis.is_linear(5.5, 4.0)


def test_a_finished_bench_run_parses():
    """The last ``make bench`` study (benchmarks/work/study), if there is one."""
    res = bench_settings.WORK / "study" / "results"
    if not (res / "benchmarks").is_dir():
        pytest.skip("needs an optional input: a finished `make bench` run in benchmarks/work/study")
    b = results.read_benchmarks(res)
    jobs = analysis.estimates_jobs(b, results.read_estimate_artifacts(res))
    assert len(jobs) == (b["rule"] == "estimates").sum() > 0
    assert (jobs["n_computed"] > 0).all() and np.isfinite(jobs["overhead_s"]).all()


def test_overlays_go_in_one_configfile_option():
    """Snakemake keeps only the last of repeated --configfile options."""
    cmd = runner.snakemake_cmd([Path("a.yaml"), Path("b.yaml")])
    assert cmd.count("--configfile") == 1
    i = cmd.index("--configfile")
    assert cmd[i + 1 : i + 3] == ["a.yaml", "b.yaml"] and cmd[i + 3].startswith("-j")
    make = runner.make_tables_cmd([Path("a.yaml"), Path("b.yaml")])
    assert make[-1] == "tables" and any("--configfile a.yaml b.yaml" in x for x in make)


def _report(results_dir, tmp_path) -> dict:
    """A report made of the small results/ tree and figures written here."""
    log = f"results/logs/{PAPER}.log"
    rows = [
        _proc(100, 1, 2.0, 16.0, 90.0, None, [], {"200": 7.5, "300": 1.0}),
        _proc(201, 200, 7.0, 0.0, 320.0, "estimates", [log], {}),
    ]
    path = tmp_path / "proc.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    run = {"pid": 100, "proclog": str(path), "cpu_s": 20.0, "wall_s": 12.0,
           "machine_cpu_s": 24.0, "load_before": (0.2, 0.3, 0.4)}  # fmt: skip
    analysis_ = bench_study.analyse_run(tmp_path, run)
    noop = [{"wall_s": w, "cpu_s": 1.0, "nothing_to_do": True} for w in (2.0, 2.5, 4.0)]
    est = [
        {"estimator": "adaptive", "label": "adaptive", "with_fits": False, "samples": 10,
         "steps": 1500, "wall_s": 0.05, "cpu_s": 0.05, "ms_per_sample": 5.0,
         "wall_ms_per_sample": 5.0},
        {"estimator": "ica", "label": "ica", "with_fits": False, "samples": 10, "steps": 1500,
         "wall_s": 0.03, "cpu_s": 0.03, "ms_per_sample": 3.0, "wall_ms_per_sample": 3.0},
    ]  # fmt: skip
    sim = {"samples": 10, "steps": 100, "simulate_s": 0.1, "simulate_first_s": 0.2,
           "lsim_s": 3.0, "lsim_timed_samples": 10, "repeats": 5, "ratio": 30.0,
           "ratio_first": 15.0}  # fmt: skip
    one = scale.scale_summary(run, analysis_)
    return {
        "command": "python benchmarks/run.py",
        "config": None,
        "machine": {**bench_machine.machine(), "load": (1.5, 1.0, 1.0)},
        "simulate": sim,
        "estimators": est,
        "study": {"run": run, **analysis_, "noop": noop},
        "imports": dict.fromkeys(bench_imports.STARTUP_IMPORTS, 0.5),
        "scale": {
            "by_n": {500: one, 2000: {**one, "samples": one["samples"] * 2}},
            "by_length": {140.0: one, 560.0: {**one, "samples": one["samples"] / 4}},
            "shard_size": 500,
            "conditions": ["paper", "events"],
            "length_samples": 10,
        },
        "cli": {
            "drive_m": 700.0,
            "speed_kmh": 54.0,
            "calibrate": None,
            "commands": [
                {
                    "command": "roadest estimate drive1.csv",
                    "repeats": 3,
                    "wall_s": 2.5,
                    "cpu_s": 2.25,
                }
            ],
        },  # fmt: skip
    }


def test_analyse_run_reads_records_not_logs(results_dir, tmp_path):
    a = _report(results_dir, tmp_path)["study"]
    assert a["compute_s"] == pytest.approx(7.75)  # every artifact, old ones too
    assert a["snakemake_own_s"] == pytest.approx(20.0 - 8.5)
    assert a["exact_missing"] == 3  # events, roads, tables: their cpu_time stands in
    assert a["jobs"].loc[EVENTS, "computed"] == "ica"  # by its record
    assert a["parts"].loc[EVENTS, "scoring"] == 1.0 and np.isnan(a["parts"].loc[PAPER, "scoring"])


def test_render_states_each_figure_beside_its_target(results_dir, tmp_path):
    """The README from a report made of the small results/ tree: every section, and the
    verdicts that follow from the numbers written here."""
    text = readme.render(_report(results_dir, tmp_path))
    for heading in ("The machine", "1. Overhead", "2. The whole study", "3. No-op", "4. Est",
                    "5. Scale", "6. The `roadest` command"):  # fmt: skip
        assert f"## {heading}" in text
    assert "**Warning: the 1-minute load average was 1.50" in text
    # overheads: cpu_time 7.25 and 5.5 minus compute 4.25 and 3.0 and scoring a quarter of
    # it: 1.9375 and 1.75 s, median 1.84 s
    assert (
        "| overhead: `cpu_time` - `compute_cpu_s` - `scoring_cpu_s` | 1.84 s | 1.94 s |"
        " median <= 0.5 s (**missed**) |" in text
    )
    assert "| wall time, median of 3 | 2.5 s | <= 3.0 s (met) |" in text
    assert (
        "| adaptive | 0.05 | 5.0 | 5.0 | <= 4 ms, speed goal (**missed**);"
        " <= 10 ms, ceiling to stay in the study (met) |" in text
    )
    assert f"| study CPU / estimators' compute | {20 / 7.75:.2f} |" in text
    # twice the samples for the same CPU: half the CPU per sample, not linear
    assert "Not linear" in text and "2000 samples (0.50)" in text
    assert "| `roadest estimate drive1.csv` | 2.50 | 2.25 |" in text
    assert "`roadest calibrate` (on two drives): not timed" in text
    assert not re.search(r"issue|session", text, re.IGNORECASE)


def test_the_bench_speaks_of_what_it_measures():
    """The benchmarks name each figure by what it measures: no tracker or work-log references
    in their sources or in the targets' names."""
    for p in (ROOT / "benchmarks" / "roadest_bench").rglob("*.py"):
        assert not re.search(r"\bissues?\b|\bsessions?\b", p.read_text(), re.IGNORECASE), p
    assert not any("issue" in k for k in bench_settings.TARGETS)


def test_cli_section_with_and_without_calibrate():
    cli = {"drive_m": 700.0, "speed_kmh": 54.0, "commands": [], "calibrate": None}
    assert "Not measured in this run" in "\n".join(readme_cli.cli_lines(None))
    cal = {"command": "roadest calibrate drive1.csv drive2.csv", "repeats": 3, "wall_s": 4.0,
           "cpu_s": 3.5}  # fmt: skip
    text = "\n".join(readme_cli.cli_lines({**cli, "calibrate": cal}))
    assert "| `roadest calibrate drive1.csv drive2.csv` | 4.00 | 3.50 |" in text
    assert "not timed" not in text
    args = cli_timings.calibrate_args([Path("a.csv"), Path("b.csv")], Path("r.csv"), Path("c.yaml"))
    assert args[:3] == ["calibrate", "a.csv", "b.csv"] and args[3:] == [
        "--reference", "r.csv", "--out", "c.yaml"
    ]  # fmt: skip


@pytest.mark.heavy
def test_has_command_asks_this_checkouts_roadest():
    assert cli_timings.has_command("iri") and not cli_timings.has_command("no_such_command")


def test_user_environment_undoes_the_job_environment():
    original = json.dumps({"OMP_NUM_THREADS": None, "MALLOC_TOP_PAD_": "1"})
    env = {"OMP_NUM_THREADS": "1", "MALLOC_TOP_PAD_": "268435456", "HOME": "/h",
           bench_settings.ENV_MARK: "1", bench_settings.ENV_ORIGINAL: original}  # fmt: skip
    assert runner.user_environment(env) == {"MALLOC_TOP_PAD_": "1", "HOME": "/h"}
    assert runner.user_environment({"HOME": "/h"}) == {"HOME": "/h"}


def test_where_an_estimates_jobs_cpu_goes(results_dir):
    """The parts table (medians over jobs, the overhead as job CPU minus estimating) and what
    the jobs' start-up leaves of the study's ratio target, on numbers written here."""
    b = results.read_benchmarks(results_dir)
    jobs = analysis.estimates_jobs(b, results.read_estimate_artifacts(results_dir))
    jobs["cpu_exact"] = [8.0, 6.0]
    parts = pd.DataFrame(
        {"startup_cpu_s": [1.0, 2.0], "reading": [0.5, 0.5], "truth_bandpass": [0.1, 0.3],
         "estimating": [4.25, 3.0], "scoring": [1.5, 0.5], "writing": [0.1, 0.1]},
        index=jobs.index,
    ).reindex(b.index)  # fmt: skip
    parts.loc[parts["startup_cpu_s"].isna(), "startup_cpu_s"] = 0.25  # other stages: start-up
    st = {"jobs": jobs, "parts": parts, "snakemake_own_s": 60.0, "compute_s": 100.0}
    imports = dict.fromkeys(bench_imports.STARTUP_IMPORTS, 0.5)
    text = "\n".join(readme_parts.parts_lines(st, imports))
    # overheads 8 - 4.25 = 3.75 and 6 - 3 = 3: median 3.375; rests 8 - 7.45, 6 - 6.4: 0.075
    assert "| **overhead: job CPU - estimating** | 3.38 | 3.75 |" in text
    assert "| start-up: the interpreter" in text and "| 1.50 | 2.00 |" in text
    assert "| the rest (after the adapter's end: the interpreter's exit) | 0.08 | 0.55 |" in text
    assert (
        "| job CPU (exact) | 7.00 | 8.00 |" in text and "| target for the overhead | 0.5 |" in text
    )
    # 60 s of Snakemake and 1 + 2 + 0.25 + 0.25 s of start-up > 0.3 x 100 s
    assert "leaves 30 CPU s" in text and "4 jobs' start-up (`startup_cpu_s`" in text
    assert ": 64 s before any job reads" in text and "(over what the target leaves)" in text
    none = readme_parts.parts_lines({**st, "parts": parts * np.nan}, None)
    assert "Not in this run's job records" in "\n".join(none)
