"""Sections 1 to 3 of the README: the overhead per estimates job, the whole study from clean,
and the no-op re-run."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..analysis import apportioned_share, modelled_compute
from ..micro import workflow_ms
from ..settings import TARGETS
from .fmt import fmt_load, markdown, ok
from .parts import parts_lines

SAMPLING_NOTE = (
    "Snakemake samples a job's CPU every 0.5 s for its first 15 s and every 30 s after"
    " that, and keeps the last sample: `cpu_time` misses what the job spends after it,"
    " its interpreter's exit included. The exact job CPU has no such gap: it is the rusage"
    " of the job's process (the shell and the script's Python, start to exit) as"
    " Snakemake reaped it (the exit hook wraps `os.waitpid` in `os.wait4` and records it)."
)


def _stat(jobs: pd.DataFrame, col: str) -> tuple[float, float]:
    return float(jobs[col].median()), float(jobs[col].max())


def _has_exact(jobs: pd.DataFrame) -> bool:
    return "overhead_exact_s" in jobs and bool(jobs["cpu_exact"].notna().all())


def _overhead_rows(jobs: pd.DataFrame) -> list[tuple[str, tuple[float, float], str]]:
    """The rows of section 1's table: (figure, (median, max), target)."""
    lim = TARGETS["overhead_median_s"]
    o, x = _stat(jobs, "overhead_s"), _stat(jobs, "overhead_model_s")
    rows = [
        (
            "overhead: `cpu_time` - `compute_cpu_s` - `scoring_cpu_s`",
            o,
            f"median <= {lim} s ({ok(o[0], lim)})",
        ),
        ("overhead: `cpu_time` - section 4's per-sample figures", x, "cross-check"),
    ]
    exact = _has_exact(jobs)
    if exact:
        e = _stat(jobs, "overhead_exact_s")
        rows += [
            ("overhead: exact job CPU - `compute_cpu_s` - `scoring_cpu_s`", e, f"median <= {lim} s ({ok(e[0], lim)})"),
            ("overhead: exact job CPU - section 4's per-sample figures",
             _stat(jobs, "overhead_exact_model_s"), "cross-check"),
        ]  # fmt: skip
    rows += [
        ("job CPU, `cpu_time` (benchmark file)", _stat(jobs, "cpu_time"), ""),
        ("estimators' compute, sum of `compute_cpu_s`", _stat(jobs, "compute_s"), ""),
        ("their scoring, sum of `scoring_cpu_s`", _stat(jobs, "scoring_s"), ""),
        ("estimators' compute from section 4", _stat(jobs, "model_s"), ""),
    ]
    if exact:
        rows.append(("job CPU, exact (as Snakemake reaped it)", _stat(jobs, "cpu_exact"), ""))
        rows.append(("what the benchmark file misses (exact - `cpu_time`)",
                     _stat(jobs, "missed_s"), ""))  # fmt: skip
    return rows


def _by_condition(jobs: pd.DataFrame) -> pd.DataFrame:
    """Medians of the estimates jobs' figures by realism condition (``-`` for none)."""
    exact = _has_exact(jobs)
    cols = ["cpu_time", *(["cpu_exact"] if exact else []), "compute_s", "overhead_s"]
    cols += [*(["overhead_exact_s"] if exact else []), "overhead_model_s"]
    groups = jobs.groupby(jobs["cond"].where(jobs["cond"] != "", "-"))
    return groups.agg(
        jobs=("cpu_time", "size"), samples=("rows", "sum"), **{c: (c, "median") for c in cols}
    )


def with_model(jobs: pd.DataFrame, est: list[dict]) -> pd.DataFrame:
    """The estimates jobs with their modelled compute (section 4's per-sample figures) and
    the overheads and gaps derived from it (``model_s``, ``overhead_model_s``, and with the
    exact CPU ``overhead_exact_model_s`` and ``missed_s``)."""
    ref_steps = est[0]["steps"] if est else 0
    jobs = jobs.assign(model_s=modelled_compute(jobs, workflow_ms(est), ref_steps))
    jobs["overhead_model_s"] = jobs["cpu_time"] - jobs["model_s"] - jobs["scoring_s"]
    if _has_exact(jobs):
        jobs["overhead_exact_model_s"] = jobs["cpu_exact"] - jobs["model_s"] - jobs["scoring_s"]
        jobs["missed_s"] = jobs["cpu_exact"] - jobs["cpu_time"]
    return jobs


def overhead_lines(study: dict, est: list[dict]) -> list[str]:
    """Section 1: each estimates job's CPU against its estimators' compute."""
    jobs = study["jobs"]
    ref_steps = est[0]["steps"] if est else 0
    lines = [
        "## 1. Overhead per estimates job",
        "",
        f"Each of the {len(jobs)} estimates jobs (one per cell's shard) runs and scores every"
        " estimator. Its overhead is its CPU minus its estimators' compute and scoring: the"
        " job's `cpu_time` (its Snakemake benchmark file) minus the sums of"
        " `roadest.compute_cpu_s` and `roadest.scoring_cpu_s` (process time inside the job,"
        " in each estimates and errors artifact's metadata) of the estimators it computed"
        " (those whose artifacts it wrote after it began, by its job record"
        " `results/logs/<job>.json`). Cross-check: the same job CPU minus the per-sample"
        " CPU of section 4 x the job's samples x its time steps / the batch's"
        f" {ref_steps} steps (cost taken as proportional to the run's steps).",
        "",
        "| per job | median | max | target |",
        "| --- | --- | --- | --- |",
    ]
    if len(jobs):
        jobs = with_model(jobs, est)
        lines += [
            f"| {n} | {a:.2f} s | {b:.2f} s | {tg} |" for n, (a, b), tg in _overhead_rows(jobs)
        ]
        if _has_exact(jobs) and float(jobs["missed_s"].median()) > 0.1:
            lines += [
                "",
                f"**The benchmark files miss {float(jobs['missed_s'].median()):.2f} s of a"
                f" median estimates job's CPU (up to {float(jobs['missed_s'].max()):.2f} s):"
                " judge the overhead by the exact job CPU.**",
            ]
        lines += ["", "Medians by condition (s):", "", markdown(_by_condition(jobs))]
    missing = study.get("exact_missing")
    note = f" {missing} jobs had no exit record and count with their `cpu_time`." if missing else ""
    return [*lines, "", SAMPLING_NOTE + note, ""]


def _realism_rows(study: dict, run: dict) -> list[str]:
    """The realism study's share of the CPU: rows of the study's table."""
    lim = TARGETS["realism_share"]

    def row(label, r):
        return (
            f"| realism study: {label} | {r['share']:.1%} ({r['realism_s']:.0f} s in"
            f" {r['realism_jobs']} jobs / {r['rest_s']:.0f} s in {r['rest_jobs']}) |"
            f" <= {lim:.0%} ({ok(r['share'], lim)}) |"
        )

    label = "CPU (`cpu_time`) of the jobs with a condition other than paper / the rest"
    rows = [row(label, study["realism"])]
    if study.get("realism_exact"):
        rows.append(row("the same with the exact job CPU", study["realism_exact"]))
        share = apportioned_share(study, run)
        rows.append(
            "| realism study: exact, and the CPU outside the jobs shared out by job count |"
            f" {share:.1%} | <= {lim:.0%} ({ok(share, lim)}) |"
        )
    return rows


def _study_table(study: dict, run: dict, cmd: str) -> list[str]:
    """Section 2's heading, its table of figures against their targets."""
    t, cpu, wall, compute = TARGETS, run["cpu_s"], run["wall_s"], study["compute_s"]
    peak, exact_peak, lim = study["peak_rss_mb"], study["peak_rss_exact_mb"], t["peak_rss_mb"]
    return [
        "## 2. The whole study from clean",
        "",
        f"`{cmd}` in a scratch copy of the working tree; {len(study['bench'])} jobs,"
        f" {study['samples']} samples in the estimates jobs. The study's CPU is that of"
        " Snakemake and every job: the rusage `os.wait4` returns for the snakemake process"
        " (its own CPU and that of every descendant it waited for).",
        "",
        "| figure | value | target |",
        "| --- | --- | --- |",
        f"| wall time | {wall:.0f} s | |",
        f"| CPU of Snakemake and all jobs | {cpu:.0f} s | |",
        f"| estimators' compute (sum of `compute_cpu_s`, {len(study['artifacts'])} artifacts)"
        f" | {compute:.0f} s | |",
        f"| study CPU / estimators' compute | {cpu / compute:.2f} |"
        f" <= {t['cpu_ratio']} ({ok(cpu / compute, t['cpu_ratio'])}) |",
        f"| wall / study CPU (2 cores) | {wall / cpu:.2f} |"
        f" <= {t['wall_cpu_ratio']} ({ok(wall / cpu, t['wall_cpu_ratio'])}) |",
        *_realism_rows(study, run),
        f"| peak job memory (`max_rss`, benchmark files) | {peak:.0f} MB |"
        f" <= {lim:.0f} MB ({ok(peak, lim)}) |",
        "| peak job memory (exact: the peak resident memory, `VmHWM`, of the job's Python) |"
        f" {exact_peak:.0f} MB | <= {lim:.0f} MB ({ok(exact_peak, lim)}) |",
        f"| size of results/ | {study['results_mb']:.0f} MB | |",
        "",
    ]


def _machine_and_stages(study: dict, run: dict, cores: int) -> list[str]:
    """The machine's busy CPU during the run, results/ by stage, CPU by stage."""
    cpu, wall = run["cpu_s"], run["wall_s"]
    st = study["stages"].copy()
    st["share_of_study"] = st["cpu_s"] / cpu
    return [
        f"The machine was busy for {run['machine_cpu_s']:.0f} CPU s during the run"
        f" ({run['machine_cpu_s'] / (max(cores, 1) * wall):.0%} of its {cores} cores; load"
        f" average {fmt_load(run['load_before'])} just before):"
        f" {max(run['machine_cpu_s'] - cpu, 0):.0f} s of it went to other processes.",
        "",
        "Size of results/data by stage (MB): "
        + ", ".join(f"{k} {v:.0f}" for k, v in study["data_mb"].items())
        + ".",
        "",
        "CPU by stage (sums over the stage's jobs; `cpu_s` from the benchmark files,"
        " `cpu_exact_s` the exact job CPU; `max_s` the longest job, s; `max_rss_mb` the"
        " largest job's peak memory):",
        "",
        markdown(st),
        "",
    ]


def _outside_lines(study: dict, run: dict) -> list[str]:
    """Where the CPU outside the jobs' benchmark files went."""
    cpu = run["cpu_s"]
    outside = cpu - study["jobs_cpu_s"]
    gap = study["jobs_exact_s"] - study["jobs_cpu_s"]
    own = study["snakemake_own_s"]
    other = study["children_s"] - study["jobs_exact_s"]
    text = (
        f"CPU outside the jobs' benchmark files: {outside:.0f} s of the study's {cpu:.0f} s"
        f" ({outside / cpu:.0%}; the benchmark files sum to {study['jobs_cpu_s']:.0f} s)."
    )
    if np.isfinite(own) and np.isfinite(gap) and np.isfinite(other):
        text += (
            f" Of it: Snakemake's own process {own:.0f} s (start-up, building the DAG,"
            " scheduling, writing each job's script, checking its outputs: the study's CPU"
            " minus that of the children it reaped), what the benchmark files miss of the"
            f" jobs {gap:.0f} s (their exact CPU is {study['jobs_exact_s']:.0f} s: the tail after"
            " Snakemake's last sample, the interpreter's exit, the shell), and"
            f" {other:.0f} s other processes Snakemake started."
        )
    return [text, ""]


def noop_lines(noop: list[dict]) -> list[str]:
    """Section 3: the Makefile's ``tables`` recipe again with nothing changed."""
    walls = [r["wall_s"] for r in noop]
    cpus = [r["cpu_s"] for r in noop]
    med = float(np.median(walls)) if walls else np.nan
    lim = TARGETS["noop_s"]
    found = "" if all(r["nothing_to_do"] for r in noop) else " **it found work to do**"
    return [
        "## 3. No-op re-run",
        "",
        "The Makefile's `tables` recipe (flock, stale locks removed, snakemake) run again in"
        " the same copy with nothing changed:" + found,
        "",
        "| figure | value | target |",
        "| --- | --- | --- |",
        f"| wall time, median of {len(walls)} | {med:.1f} s | <= {lim} s ({ok(med, lim)}) |",
        f"| each run | {', '.join(f'{w:.1f}' for w in walls)} s | |",
        f"| CPU of each run | {', '.join(f'{c:.1f}' for c in cpus)} s | |",
        "",
    ]


def study_lines(study: dict, est: list[dict], report: dict) -> list[str]:
    """Sections 1 to 3 from :func:`~roadest_bench.study.bench_study`'s figures."""
    run = study["run"]
    overlay = [f"--configfile {report['config']}"] if report.get("config") else []
    cmd = " ".join(["snakemake --profile profiles/default", *overlay, "-j2 tables"])
    lines = overhead_lines(study, est)
    if "parts" in study:
        lines += parts_lines(study, report.get("imports"))
    lines += _study_table(study, run, cmd)
    lines += _machine_and_stages(study, run, report["machine"]["cores"])
    lines += _outside_lines(study, run)
    return lines + noop_lines(study["noop"])
