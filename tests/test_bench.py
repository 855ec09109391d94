"""The pure helpers of benchmarks/run.py (``make bench``): benchmark files, artifacts, logs and
the exit hook's process records, checked on small files written here with known values, and
the scale overlay against the workflow's own config checks and cell list."""

import importlib.util
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from roadest import config, design, io

ROOT = Path(__file__).resolve().parents[1]
HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
CELL = "road~C/cond~{cond}/param~mkc/var~60/speed~54/snr~9.5"


def _load():
    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "benchmarks" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bench = _load()


def _tsv(path: Path, s: float, rss, cpu) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + f"{s}\t0:00:0{int(s)}\t{rss}\t1\t1\t1\t0\t0\t50\t{cpu}\n")


def _estimator(results: Path, cell: str, name: str, cpu: float, rows: int, steps: int) -> None:
    rel = f"{cell}/estimator~{name}/shard~0.parquet"
    meta = {"stage": "estimates", "compute_cpu_s": cpu, "speed_kmh": 54.0, "dt": 1e-3}
    frame = {"sample": np.arange(rows), "shard": np.zeros(rows, int)}
    io.write_artifact(frame, str(results / "data" / "estimates" / rel), meta)
    io.write_artifact(
        {"sample": np.arange(1)},
        str(results / "data" / "examples" / rel),
        {**meta, "stage": "examples"},
        series={"road": np.zeros((1, steps))},
    )


@pytest.fixture
def results(tmp_path):
    """A small results/ tree: two estimates jobs (paper, events), a roads job, tables."""
    r = tmp_path / "results"
    paper, events = CELL.format(cond="paper"), CELL.format(cond="events")
    _tsv(r / "benchmarks" / "estimates" / f"{paper}/shard~0.tsv", 9.0, 300.5, 7.25)
    _tsv(r / "benchmarks" / "estimates" / f"{events}/shard~0.tsv", 8.0, 410.0, 5.5)
    _tsv(r / "benchmarks" / "roads" / "road~C/cond~events/shard~0.tsv", 2.0, 120.0, 1.5)
    _tsv(r / "benchmarks" / "tables.tsv", 1.0, "NA", "NA")
    _estimator(r, paper, "wiener", 0.25, 10, 3000)
    _estimator(r, paper, "ica", 4.0, 10, 3000)
    _estimator(r, events, "wiener", 0.5, 10, 3000)
    _estimator(r, events, "ica", 3.0, 10, 3000)
    log = r / "logs" / "estimates" / f"{events}/shard~0.log"
    log.parent.mkdir(parents=True)
    log.write_text("x INFO start\nx INFO to estimate: ['ica']; up to date: ['wiener']\n")
    return r


def test_path_keys_and_job_key():
    assert bench.path_keys(["estimates", "road~C", "snr~9.5", "shard~0"]) == {
        "road": "C",
        "snr": "9.5",
        "shard": "0",
    }
    assert (
        bench.job_key("estimates/road~C/snr~9.5/shard~0.tsv") == "estimates/road~C/snr~9.5/shard~0"
    )
    assert bench.job_key("tables.tsv") == "tables"


def test_read_benchmarks(results):
    b = bench.read_benchmarks(results)
    assert sorted(b["rule"]) == ["estimates", "estimates", "roads", "tables"]
    paper = "estimates/" + CELL.format(cond="paper") + "/shard~0"
    assert b.loc[paper, "cpu_time"] == 7.25 and b.loc[paper, "max_rss"] == 300.5
    assert b.loc[paper, "cond"] == "paper" and b.loc["tables", "cond"] == ""
    assert np.isnan(b.loc["tables", "cpu_time"])  # NA: not measured
    with pytest.raises(ValueError, match="no benchmark files"):
        bench.read_benchmarks(results / "nowhere")


def test_computed_estimators():
    assert bench.computed_estimators("to estimate: ['a', 'b']; up to date: []") == ["a", "b"]
    assert bench.computed_estimators("to estimate: []; up to date: ['a']") == []
    assert bench.computed_estimators("start estimates\nfailed") is None


def test_estimates_jobs_overhead(results):
    b = bench.read_benchmarks(results)
    arts = bench.read_estimate_artifacts(results)
    assert len(arts) == 4 and set(arts["steps"]) == {3000} and set(arts["rows"]) == {10}
    jobs_ = b.index[b["rule"] == "estimates"]
    computed = bench.read_computed(results, jobs_)
    jobs = bench.estimates_jobs(b, arts, computed, exact_cpu={jobs_[0]: 8.0})
    paper = "estimates/" + CELL.format(cond="paper") + "/shard~0"
    events = "estimates/" + CELL.format(cond="events") + "/shard~0"
    # no log for the paper job: every estimator it wrote counts
    assert jobs.loc[paper, "compute_s"] == pytest.approx(4.25)
    assert jobs.loc[paper, "overhead_s"] == pytest.approx(7.25 - 4.25)
    # the events job computed ica only (its log): wiener's artifact is an older run's
    assert jobs.loc[events, "computed"] == "ica"
    assert jobs.loc[events, "overhead_s"] == pytest.approx(5.5 - 3.0)
    exact = jobs["cpu_exact"].to_dict()
    assert exact[jobs_[0]] == 8.0 and np.isnan(exact[jobs_[1]])
    # per-sample figures: 1 ms (ica) x 10 samples x 3000 / 1500 steps = 0.02 s
    model = bench.modelled_compute(jobs, {"ica": 1.0, "wiener": 0.5}, 1500)
    assert model[events] == pytest.approx(1e-3 * 10 * 2)
    assert model[paper] == pytest.approx(1.5e-3 * 10 * 2)
    with pytest.raises(ValueError, match="ref_steps"):
        bench.modelled_compute(jobs, {}, 0)


def test_realism_share_and_stages(results):
    b = bench.read_benchmarks(results)
    r = bench.realism_share(b)
    assert (r["realism_jobs"], r["rest_jobs"]) == (2, 2)
    assert r["realism_s"] == pytest.approx(5.5 + 1.5) and r["rest_s"] == pytest.approx(7.25)
    assert r["share"] == pytest.approx(7.0 / 7.25)
    st = bench.stage_table(b)
    assert st.loc["estimates", "jobs"] == 2 and st.loc["estimates", "cpu_s"] == 12.75
    assert st.loc["estimates", "max_rss_mb"] == 410.0


def test_read_proclog_and_job_cpu(tmp_path):
    log = "results/logs/estimates/road~C/shard~0.log"
    rows = [
        {
            "pid": 100,
            "ppid": 1,
            "cpu_s": 2.0,
            "children_cpu_s": 9.0,
            "maxrss_mb": 90.0,
            "rule": None,
            "log": [],
            "reaped": {"200": 3.0, "300": 1.25, "400": 0.5},
        },
        # a job's Python started by a shell (pid 200) that Snakemake reaped
        {
            "pid": 201,
            "ppid": 200,
            "cpu_s": 2.5,
            "children_cpu_s": 0.0,
            "maxrss_mb": 300.0,
            "rule": "estimates",
            "log": [log],
            "reaped": {},
        },
        # a job's Python that Snakemake started and reaped itself
        {
            "pid": 300,
            "ppid": 100,
            "cpu_s": 1.0,
            "children_cpu_s": 0.0,
            "maxrss_mb": 100.0,
            "rule": "tables",
            "log": ["results/logs/tables.log"],
            "reaped": {},
        },
        # a job whose process was not reaped by the main process: its own figure
        {
            "pid": 500,
            "ppid": 7,
            "cpu_s": 0.75,
            "children_cpu_s": 0.25,
            "maxrss_mb": 100.0,
            "rule": "roads",
            "log": ["results/logs/roads/road~C/shard~0.log"],
            "reaped": {},
        },
    ]
    path = tmp_path / "proc.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    proc = bench.read_proclog(path)
    assert list(proc["job"]) == ["", "estimates/road~C/shard~0", "tables", "roads/road~C/shard~0"]
    assert bench.reaped_by(proc, 100) == {200: 3.0, 300: 1.25, 400: 0.5}
    assert bench.job_cpu(proc, 100) == {
        "estimates/road~C/shard~0": 3.0,
        "tables": 1.25,
        "roads/road~C/shard~0": 1.0,
    }
    assert bench.read_proclog(tmp_path / "absent.jsonl").empty


def test_hook_records_the_reaped_childs_cpu(tmp_path):
    """The hook's os.waitpid wrapper records a child's CPU as the OS accounts it: checked
    against the CPU time the child measures for itself."""
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(bench.HOOK.format(var=bench.PROCLOG_VAR))
    child = "import time\nblock = bytearray(80 * 2**20)\n"  # 80 MB, touched (zeroed)
    child += "t = time.process_time()\nwhile time.process_time() - t < 0.2: pass\n"
    child += "print(time.process_time())"
    parent = textwrap.dedent(f"""
        import subprocess, sys
        out = subprocess.run([sys.executable, "-c", {child!r}], capture_output=True, text=True)
        print(out.stdout.strip())
    """)
    proclog = tmp_path / "proc.jsonl"
    env = {**os.environ, "PYTHONPATH": str(hook), bench.PROCLOG_VAR: str(proclog)}
    out = subprocess.run(
        [sys.executable, "-c", parent], env=env, capture_output=True, text=True, check=True
    )
    own = float(out.stdout.split()[-1])  # the child's process_time before its exit
    proc = bench.read_proclog(proclog)
    assert len(proc) == 2
    top = proc[proc["ppid"] == os.getpid()].iloc[0]
    (cpu,) = top["reaped"].values()
    assert own <= cpu <= own + 0.5  # plus the child's interpreter exit
    low = proc[proc["ppid"] != os.getpid()].iloc[0]  # the child's own record
    assert 80 <= low["maxrss_mb"] <= 80 + 100  # its peak: the block and the interpreter


def test_scale_overlay_gives_the_reduced_cells():
    base = config.read_yaml(ROOT / "config" / "config.yaml")
    conditions = ["paper", *list(base["conditions"])[:1]]
    overlay = bench.scale_overlay(base, conditions, 2000, 500, road_length_m=520)
    cfg = config.validate(config.merge(base, overlay))
    cells = design.cells(cfg)
    assert sorted(c.condition for c in cells) == sorted(conditions)
    assert {(c.road_class, c.param, c.var_pct, c.speed_kmh, c.snr_db) for c in cells} == {
        ("C", "mkc", 60.0, 54.0, 9.5)
    }
    assert design.n_shards(cfg.n_samples, cfg.shard_size) == 4 and cfg.road_length_m == 520
    with pytest.raises(ValueError, match="not conditions"):
        bench.scale_overlay(base, ["paper", "no_such"], 500, 500)


def test_growth_and_linearity():
    assert bench.growth({140: 2.0, 560: 8.0, 2240: 40.0}) == {140: 1.0, 560: 4.0, 2240: 20.0}
    assert bench.is_linear(4.4, 4.0) and not bench.is_linear(5.5, 4.0)


def test_a_finished_bench_run_parses():
    """The last ``make bench`` study (benchmarks/work/study), if there is one."""
    results = bench.WORK / "study" / "results"
    if not (results / "benchmarks").is_dir():
        pytest.skip("no make bench run in benchmarks/work/study")
    b = bench.read_benchmarks(results)
    arts = bench.read_estimate_artifacts(results)
    jobs = bench.estimates_jobs(b, arts)
    assert len(jobs) == (b["rule"] == "estimates").sum() > 0
    assert (jobs["n_computed"] > 0).all() and np.isfinite(jobs["overhead_s"]).all()


def test_overlays_go_in_one_configfile_option():
    """Snakemake keeps only the last of repeated --configfile options."""
    cmd = bench.snakemake_cmd([Path("a.yaml"), Path("b.yaml")])
    assert cmd.count("--configfile") == 1
    i = cmd.index("--configfile")
    assert cmd[i + 1 : i + 3] == ["a.yaml", "b.yaml"] and cmd[i + 3].startswith("-j")
    make = bench.make_tables_cmd([Path("a.yaml"), Path("b.yaml")])
    assert make[-1] == "tables" and any("--configfile a.yaml b.yaml" in x for x in make)


def test_render_states_each_figure_beside_its_target(results, tmp_path):
    """The README from a report made of the small results/ tree: every section, and the
    verdicts that follow from the numbers written here."""
    log = "results/logs/estimates/" + CELL.format(cond="paper") + "/shard~0.log"
    proclog = tmp_path / "proc.jsonl"
    rows = [
        {
            "pid": 100,
            "ppid": 1,
            "cpu_s": 2.0,
            "children_cpu_s": 16.0,
            "maxrss_mb": 90.0,
            "rule": None,
            "log": [],
            "reaped": {"200": 7.5, "300": 1.0},
        },
        {
            "pid": 201,
            "ppid": 200,
            "cpu_s": 7.0,
            "children_cpu_s": 0.0,
            "maxrss_mb": 320.0,
            "rule": "estimates",
            "log": [log],
            "reaped": {},
        },
    ]
    proclog.write_text("".join(json.dumps(r) + "\n" for r in rows))
    run = {"pid": 100, "proclog": str(proclog), "cpu_s": 20.0, "wall_s": 12.0,
           "machine_cpu_s": 24.0, "load_before": (0.2, 0.3, 0.4)}  # fmt: skip
    analysis = bench.analyse_run(tmp_path, run)
    assert analysis["compute_s"] == pytest.approx(7.75)  # every artifact, old ones too
    assert analysis["snakemake_own_s"] == pytest.approx(20.0 - 8.5)
    assert analysis["exact_missing"] == 3  # events, roads, tables: their cpu_time stands in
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
    one = bench.scale_summary(run, analysis)
    report = {
        "command": "python benchmarks/run.py",
        "config": None,
        "machine": {**bench.machine(), "load": (1.5, 1.0, 1.0)},
        "simulate": sim,
        "estimators": est,
        "study": {"run": run, **analysis, "noop": noop},
        "scale": {
            "by_n": {500: one, 2000: {**one, "samples": one["samples"] * 2}},
            "by_length": {140.0: one, 560.0: {**one, "samples": one["samples"] / 4}},
            "shard_size": 500,
            "conditions": ["paper", "events"],
            "length_samples": 10,
        },
    }
    text = bench.render(report)
    for heading in ("The machine", "1. Overhead", "2. The whole study", "3. No-op", "4. Est",
                    "5. Scale"):  # fmt: skip
        assert f"## {heading}" in text
    assert "**Warning: the 1-minute load average was 1.50" in text
    # overhead medians: cpu_time 7.25 and 5.5 minus 4.25 and 3.0 -> 2.75 s
    assert (
        "| overhead: `cpu_time` - `compute_cpu_s` | 2.75 s | 3.00 s | median <= 0.5 s (**missed**) |"
        in text
    )
    assert "| wall time, median of 3 | 2.5 s | <= 3.0 s (met) |" in text
    assert (
        "| adaptive | 0.05 | 5.0 | 5.0 | <= 4 ms, issue 16 (**missed**); <= 10 ms, issue 14 (met) |"
        in text
    )
    assert f"| study CPU / estimators' compute | {20 / 7.75:.2f} |" in text
    # twice the samples for the same CPU: half the CPU per sample, not linear
    assert "Not linear" in text and "2000 samples (0.50)" in text


def test_user_environment_undoes_the_job_environment():
    original = json.dumps({"OMP_NUM_THREADS": None, "MALLOC_TOP_PAD_": "1"})
    env = {"OMP_NUM_THREADS": "1", "MALLOC_TOP_PAD_": "268435456", "HOME": "/h",
           bench.ENV_MARK: "1", bench.ENV_ORIGINAL: original}  # fmt: skip
    assert bench.user_environment(env) == {"MALLOC_TOP_PAD_": "1", "HOME": "/h"}
    assert bench.user_environment({"HOME": "/h"}) == {"HOME": "/h"}


def test_job_parts_are_read_from_the_logs(results):
    """The CPU by part of make_estimates.py's log lines; NaN for what a log does not give."""
    text = (
        "t INFO start estimates: {'road': 'C'}; start-up 1.250 CPU s\n"
        "t INFO wiener on 10 samples: 0 flagged; mean relative_error 1.0 %; 0.25 CPU s\n"
        "t INFO CPU s: reading 0.400, the true road's band-pass 0.125, estimating 4.250,"
        " scoring 1.500, writing 0.050\n"
        "t INFO done in 9.000 s, 8.000 CPU s\n"
    )
    assert bench.job_parts(text) == {"startup": 1.25, "reading": 0.4, "truth_bandpass": 0.125,
                                     "estimating": 4.25, "scoring": 1.5, "writing": 0.05}  # fmt: skip
    other = bench.job_parts("t INFO start roads: {}; start-up 0.300 CPU s\n")
    assert other["startup"] == 0.3 and np.isnan(other["scoring"])
    assert all(np.isnan(v) for v in bench.job_parts("").values())
    # the fixture's estimates jobs: the paper job's log is missing, the events job's has no parts
    b = bench.read_benchmarks(results)
    parts = bench.read_job_parts(results, b.index)
    assert list(parts.columns) == list(bench.PART_NAMES) and parts.isna().all().all()


def test_where_an_estimates_jobs_cpu_goes(results):
    """The parts table (medians over jobs, the overhead as job CPU minus estimating) and what
    the jobs' start-up leaves of the study's ratio target, on numbers written here."""
    b = bench.read_benchmarks(results)
    jobs = bench.estimates_jobs(b, bench.read_estimate_artifacts(results))
    jobs["cpu_exact"] = [8.0, 6.0]
    parts = pd.DataFrame(
        {"startup": [1.0, 2.0], "reading": [0.5, 0.5], "truth_bandpass": [0.1, 0.3],
         "estimating": [4.25, 3.0], "scoring": [1.5, 0.5], "writing": [0.1, 0.1]},
        index=jobs.index,
    ).reindex(b.index)  # fmt: skip
    parts.loc[parts["startup"].isna(), "startup"] = 0.25  # the other stages log the start-up only
    study = {"jobs": jobs, "parts": parts, "snakemake_own_s": 60.0, "compute_s": 100.0}
    imports = dict.fromkeys(bench.STARTUP_IMPORTS, 0.5)
    text = "\n".join(bench._parts_lines(study, imports))
    # overheads 8 - 4.25 = 3.75 and 6 - 3 = 3: median 3.375; rests 8 - 7.45, 6 - 6.4: 0.075
    assert "| **overhead: job CPU - estimating** | 3.38 | 3.75 |" in text
    assert "| start-up: the interpreter" in text and "| 1.50 | 2.00 |" in text
    assert "| the rest (after the log's last line: the interpreter's exit) | 0.08 | 0.55 |" in text
    assert (
        "| job CPU (exact) | 7.00 | 8.00 |" in text and "| target for the overhead | 0.5 |" in text
    )
    # 60 s of Snakemake and 1 + 2 + 0.25 + 0.25 s of start-up > 0.3 x 100 s
    assert "leaves 30 CPU s" in text and "4 jobs' start-up (their logs' first lines) 4 s" in text
    assert ": 64 s before any job reads" in text and "(over what the target leaves)" in text
    assert "Not in this run's logs" in "\n".join(
        bench._parts_lines({**study, "parts": parts * np.nan}, None)
    )
