"""Section 1's "Where an estimates job's CPU goes": the parts of each estimates job's CPU from
its job record, the import costs beside them, and what the start-up leaves of the study's
ratio target."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..results import PART_NAMES
from ..settings import TARGETS

COLUMNS = ["startup_cpu_s", *PART_NAMES]


def _rows(p: pd.DataFrame, cpu: pd.Series, exact: bool) -> list[tuple[str, pd.Series]]:
    rest = cpu - p[COLUMNS].sum(axis=1)
    return [
        ("start-up: the interpreter, Snakemake's preamble, the adapter's imports (numpy, pyarrow,"
         " scipy)", p["startup_cpu_s"]),
        ("reading and checking the inputs", p["reading"]),
        ("the true road's band-pass (once per block, shared by the estimators)",
         p["truth_bandpass"]),
        ("scoring every estimator (`study.sample_errors`)", p["scoring"]),
        ("writing the outputs", p["writing"]),
        ("the rest (after the adapter's end: the interpreter's exit)", rest),
        ("**overhead: job CPU - estimating**", cpu - p["estimating"]),
        ("estimating (`compute_cpu_s`, summed)", p["estimating"]),
        ("job CPU" + (" (exact)" if exact else " (`cpu_time`)"), cpu),
    ]  # fmt: skip


def _imports_lines(imports: dict) -> list[str]:
    return [
        "For scale, fresh processes importing one thing each (median of 3, CPU s, at"
        " another moment of the run): the interpreter alone"
        f" {imports['interpreter']:.2f}, numpy with pyarrow (`from roadest import artifact_files`,"
        f" every stage's job) {imports['every job (roadest.artifact_files: numpy, pyarrow)']:.2f},"
        f" `import scipy.signal` {imports['scipy.signal']:.2f},"
        " `import sklearn.decomposition` (pandas and scipy.stats with it)"
        f" {imports['scikit-learn']:.2f}, all that an estimates job imports"
        f" {imports['an estimates job']:.2f}. scikit-learn is imported on `ica`'s first"
        " block, so its import counts in `ica`'s `compute_cpu_s` above, not in the"
        " overhead.",
        "",
    ]


def _budget_lines(study: dict) -> list[str]:
    """What Snakemake's own process and the jobs' start-up leave of the ratio target."""
    t, startup = TARGETS, study["parts"]["startup_cpu_s"]
    if not (np.isfinite(study.get("snakemake_own_s", np.nan)) and startup.notna().any()):
        return []
    allowed = (t["cpu_ratio"] - 1.0) * study["compute_s"]
    least = study["snakemake_own_s"] + float(startup.sum())
    return [
        f"The study's ratio target ({t['cpu_ratio']}) leaves {allowed:.0f} CPU s for"
        " everything but estimating. Snakemake's own process took"
        f" {study['snakemake_own_s']:.0f} s of this run and its {int(startup.notna().sum())}"
        f" jobs' start-up (`startup_cpu_s` of their job records) {float(startup.sum()):.0f} s"
        f" more: {least:.0f} s before any job reads, simulates or scores anything"
        + (" (over what the target leaves)." if least > allowed else "."),
        "",
    ]


def parts_lines(study: dict, imports: dict | None) -> list[str]:
    """Where the estimates jobs' CPU goes, from their job records (``parts_cpu_s``), and
    what the jobs' start-up leaves of the study's ratio target."""
    jobs, parts = study["jobs"], study["parts"]
    lines = ["### Where an estimates job's CPU goes", ""]
    p = parts.reindex(jobs.index) if len(jobs) else parts.iloc[:0]
    p = p.dropna(subset=COLUMNS)
    if not len(p):
        return lines + ["Not in this run's job records (`results/logs/**/*.json`).", ""]
    exact = "cpu_exact" in jobs and bool(jobs["cpu_exact"].notna().all())
    cpu = jobs.loc[p.index, "cpu_exact" if exact else "cpu_time"]
    lines += [
        "Each estimates job records the CPU of its parts (`parts_cpu_s` of its job record"
        " `results/logs/<job>.json`, `time.process_time`; the start-up, `startup_cpu_s`, is"
        " what the process had used when the adapter began). Medians over the"
        f" {len(p)} jobs (so the parts need not add up to the median overhead), s:",
        "",
        "| part | median | max |",
        "| --- | --- | --- |",
        *[f"| {name} | {v.median():.2f} | {v.max():.2f} |" for name, v in _rows(p, cpu, exact)],
        f"| target for the overhead | {TARGETS['overhead_median_s']} | |",
        "",
    ]
    if imports:
        lines += _imports_lines(imports)
    return lines + _budget_lines(study)
