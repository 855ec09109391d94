"""Figures derived from a run's tables: each estimates job's overhead, CPU by stage, the
realism study's share, growth and linearity (pure functions of data frames and mappings)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from .settings import NONLINEAR


def extra_estimators(bench: pd.DataFrame) -> dict[str, set[str]]:
    """Estimates job -> the estimators that jobs of rule ``estimates_extra`` run on its cell's
    shard (their artifacts lie beside the estimates job's, under the same job key)."""
    out: dict[str, set[str]] = {}
    for job in bench.index[bench["rule"] == "estimates_extra"]:
        parts = job.split("/")[1:]
        name = [p.split("~", 1)[1] for p in parts if p.startswith("estimator~")]
        key = "/".join(["estimates", *(p for p in parts if not p.startswith("estimator~"))])
        out.setdefault(key, set()).update(name)
    return out


def estimates_jobs(
    bench: pd.DataFrame,
    artifacts: pd.DataFrame,
    computed: Mapping[str, list[str] | None] | None = None,
    exact_cpu: Mapping[str, float] | None = None,
) -> pd.DataFrame:
    """Each estimates job's CPU, its estimators' compute and its overhead.

    Parameters
    ----------
    bench : pandas.DataFrame
        :func:`~roadest_bench.results.read_benchmarks`.
    artifacts : pandas.DataFrame
        :func:`~roadest_bench.results.read_estimate_artifacts`.
    computed : mapping, optional
        Job -> the estimators it computed
        (:func:`~roadest_bench.results.computed_estimators`); a job missing or None counts
        every estimator whose artifact it wrote (so in a run from clean: all).
    exact_cpu : mapping, optional
        Job -> its process's CPU s from the exit hook (:func:`~roadest_bench.proclog.job_cpu`).
        The artifacts of an estimator a job of rule ``estimates_extra`` makes on the same
        shard (:func:`extra_estimators`) are not the estimates job's.

    Returns
    -------
    pandas.DataFrame
        Indexed by job: ``cond``, ``cpu_time`` (benchmark file, CPU s), ``compute_s`` (sum of
        ``compute_cpu_s`` of the estimators it computed), ``scoring_s`` (sum of their
        ``scoring_cpu_s``), ``overhead_s`` (the CPU less both),
        ``rows`` (samples), ``steps``, ``computed`` (the estimators, comma-separated),
        ``n_computed``; with ``exact_cpu`` also ``cpu_exact`` and ``overhead_exact_s``.
    """
    est = bench[bench["rule"] == "estimates"]
    computed = computed or {}
    extra = extra_estimators(bench)
    rows = []
    for job, b in est.iterrows():
        arts = artifacts[
            (artifacts["job"] == job) & ~artifacts["estimator"].isin(extra.get(job, ()))
        ]
        names = computed.get(job)
        done = arts if names is None else arts[arts["estimator"].isin(names)]
        row = {
            "job": job,
            "cond": b["cond"],
            "cpu_time": b["cpu_time"],
            "compute_s": float(done["compute_cpu_s"].sum()),
            "scoring_s": float(done["scoring_cpu_s"].fillna(0.0).sum()),
            "rows": int(arts["rows"].max()) if len(arts) else 0,
            "steps": float(arts["steps"].max()) if len(arts) else np.nan,
            "computed": ",".join(sorted(done["estimator"])),
            "n_computed": len(done),
        }
        work = row["compute_s"] + row["scoring_s"]
        row["overhead_s"] = row["cpu_time"] - work
        if exact_cpu is not None:
            row["cpu_exact"] = exact_cpu.get(job, np.nan)
            row["overhead_exact_s"] = row["cpu_exact"] - work
        rows.append(row)
    return pd.DataFrame(rows).set_index("job") if rows else pd.DataFrame()


def modelled_compute(
    jobs: pd.DataFrame, ms_per_sample: Mapping[str, float], ref_steps: int
) -> pd.Series:
    """Each job's estimators' compute predicted from per-sample figures: for every estimator
    it computed, ``ms_per_sample[name]`` x its samples x its steps / ``ref_steps`` (the cost
    taken as proportional to the run's time steps), in s.

    Parameters
    ----------
    jobs : pandas.DataFrame
        :func:`estimates_jobs` (``computed``, ``rows``, ``steps``).
    ms_per_sample : mapping
        Estimator -> CPU ms per sample on the reference batch.
    ref_steps : int
        Time steps of the reference batch's runs.
    """
    if ref_steps <= 0:
        raise ValueError(f"ref_steps must be > 0, got {ref_steps}")

    def one(job) -> float:
        names = [n for n in job["computed"].split(",") if n]
        per_sample = sum(ms_per_sample.get(n, np.nan) for n in names) / 1e3
        return per_sample * job["rows"] * job["steps"] / ref_steps

    return jobs.apply(one, axis=1) if len(jobs) else pd.Series(dtype=float)


def stage_table(
    bench: pd.DataFrame,
    exact: Mapping[str, float] | None = None,
    peak: Mapping[str, float] | None = None,
) -> pd.DataFrame:
    """CPU by stage: per rule the jobs, the sum of ``cpu_time`` (CPU s), the longest job (s),
    the peak ``max_rss`` (MB), and if given the sum of the exact job CPU (``exact``: job ->
    CPU s) and the largest exact peak memory (``peak``: job -> MB)."""
    b = bench.copy()
    agg = {
        "jobs": ("s", "size"),
        "cpu_s": ("cpu_time", "sum"),
        "max_s": ("s", "max"),
        "max_rss_mb": ("max_rss", "max"),
    }
    if exact is not None:
        b["cpu_exact"] = [exact.get(j, np.nan) for j in b.index]
        agg["cpu_exact_s"] = ("cpu_exact", lambda x: x.sum(min_count=1))
    if peak is not None:
        b["rss_exact"] = [peak.get(j, np.nan) for j in b.index]
        agg["rss_exact_mb"] = ("rss_exact", "max")
    return b.groupby("rule").agg(**agg)


def realism_share(bench: pd.DataFrame, column: str = "cpu_time") -> dict:
    """CPU of the jobs whose path has a realism condition other than ``paper`` (those the
    realism study adds) over the CPU of the rest of the jobs; s and the ratio."""
    realism = bench["cond"].ne("") & bench["cond"].ne("paper")
    r, rest = float(bench.loc[realism, column].sum()), float(bench.loc[~realism, column].sum())
    return {
        "realism_s": r,
        "rest_s": rest,
        "realism_jobs": int(realism.sum()),
        "rest_jobs": int((~realism).sum()),
        "share": r / rest if rest > 0 else np.nan,
    }


def apportioned_share(study: dict, run: dict) -> float:
    """The realism share with the CPU outside the jobs (exact) shared out by job count."""
    r = study["realism_exact"]
    outside = run["cpu_s"] - r["realism_s"] - r["rest_s"]
    n = r["realism_jobs"] + r["rest_jobs"]
    real = r["realism_s"] + outside * r["realism_jobs"] / n
    rest = r["rest_s"] + outside * r["rest_jobs"] / n
    return real / rest


def growth(values: Mapping[float, float]) -> dict[float, float]:
    """Each value over the value at the smallest key (1 for the smallest)."""
    if not values:
        return {}
    base = values[min(values)]
    return {k: v / base if base else np.nan for k, v in values.items()}


def is_linear(ratio: float, expected: float, tol: float = NONLINEAR) -> bool:
    """True if a measured growth ``ratio`` is within ``tol`` (a fraction) of ``expected``."""
    return bool(abs(ratio / expected - 1.0) <= tol)
