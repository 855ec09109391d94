"""The study from clean in a scratch copy (sections 1 and 2 of the README): the run, and
everything its ``results/`` and exit records tell."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from . import analysis, proclog, results
from .noop import bench_noop
from .runner import copy_project, run_measured, snakemake_cmd


def _exact(bench: pd.DataFrame, proc: pd.DataFrame, pid: int) -> tuple[dict | None, int]:
    """Job -> exact CPU s (a job without an exit record keeps its ``cpu_time``), and how many
    jobs had none; (None, 0) without any exit record."""
    if not len(proc):
        return None, 0
    recorded = proclog.job_cpu(proc, pid)
    missing = sum(j not in recorded for j in bench.index)
    return {j: recorded.get(j, float(bench.loc[j, "cpu_time"])) for j in bench.index}, missing


def analyse_run(work: Path, run: dict) -> dict:
    """Everything a finished run's ``results/`` (benchmark files, job records, estimates
    artifacts) and exit records tell (sections 1 and 2).

    A job without an exit record (none is expected) keeps its benchmark file's ``cpu_time``
    as its exact CPU; ``exact_missing`` counts them. ``parts`` holds each job's record
    (:func:`~roadest_bench.results.read_job_records`), NaN for a job without one.
    """
    res = work / "results"
    bench = results.read_benchmarks(res)
    arts = results.read_estimate_artifacts(res)
    records = results.read_job_records(res)
    proc = proclog.read_proclog(run.get("proclog") or "")
    exact, missing = _exact(bench, proc, run["pid"])
    computed = results.computed_estimators(arts, records)
    jobs = analysis.estimates_jobs(bench, arts, computed, exact)
    reaped = proclog.reaped_by(proc, run["pid"])  # Snakemake's children: the jobs and any other
    peak = proclog.job_peak(proc) if len(proc) else {}
    exact_share = None
    if exact:
        exact_share = analysis.realism_share(bench.assign(cpu_exact=pd.Series(exact)), "cpu_exact")
    return {
        "bench": bench,
        "artifacts": arts,
        "jobs": jobs,
        "proc": proc,
        "stages": analysis.stage_table(bench, exact, peak or None),
        "exact": exact,
        "exact_missing": missing,
        "jobs_cpu_s": float(bench["cpu_time"].sum()),
        "jobs_exact_s": float(np.nansum(list(exact.values()))) if exact else np.nan,
        "snakemake_own_s": run["cpu_s"] - sum(reaped.values()) if reaped else np.nan,
        "children_s": float(sum(reaped.values())) if reaped else np.nan,
        "compute_s": float(arts["compute_cpu_s"].sum()),
        "samples": int(jobs["rows"].sum()) if len(jobs) else 0,
        "peak_rss_mb": float(bench["max_rss"].max()),
        "peak_rss_exact_mb": max(peak.values(), default=np.nan),
        "results_mb": results.du_mb(res),
        "data_mb": {
            p.name: results.du_mb(p) for p in sorted((res / "data").iterdir()) if p.is_dir()
        },
        "parts": records.reindex(bench.index),
        "realism": analysis.realism_share(bench),
        "realism_exact": exact_share,
    }


def bench_study(work: Path, overlays: Sequence[Path], noop_repeats: int = 3) -> dict:
    """Sections 1 to 3: the study from clean in a scratch copy, then the no-op re-runs."""
    copy_project(work)
    run = run_measured(snakemake_cmd(overlays), work, "study")
    return {"run": run, **analyse_run(work, run), "noop": bench_noop(work, overlays, noop_repeats)}
