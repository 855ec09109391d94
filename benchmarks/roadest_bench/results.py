"""Reading a finished run's ``results/`` as data: the Snakemake benchmark files
(``results/benchmarks/**.tsv``), the job records every job writes beside its log
(``results/logs/**.json``) and the estimates artifacts' metadata (``compute_cpu_s``,
``scoring_cpu_s``). Nothing here reads a log's text."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

PART_NAMES = ("reading", "truth_bandpass", "estimating", "scoring", "writing")
"""The parts of an estimates job's CPU its record gives (``parts_cpu_s``)."""
RECORD_COLUMNS = ("stage", "startup_cpu_s", "wall_s", "cpu_s", "end", *PART_NAMES)
WRITTEN_SLACK_S = 0.1
"""An artifact modified this long before its job's start still counts as written by the job
(file-time rounding; a kept artifact is older by at least a whole earlier job)."""


def path_keys(parts: Iterable[str]) -> dict[str, str]:
    """The ``key~value`` components of a results path as a dict (``cond~paper`` ->
    ``{"cond": "paper"}``); other components are left out."""
    return dict(p.split("~", 1) for p in parts if "~" in p)


def job_key(rel: str | Path) -> str:
    """A job's key: its benchmark, log or record path relative to ``results/benchmarks`` or
    ``results/logs``, without the suffix (``estimates/road~C/.../shard~0``, ``tables``)."""
    return Path(rel).with_suffix("").as_posix()


def read_benchmarks(results: str | Path) -> pd.DataFrame:
    """Every job's Snakemake benchmark file under ``results/benchmarks``, one row per job.

    Parameters
    ----------
    results : path
        A run's ``results`` directory.

    Returns
    -------
    pandas.DataFrame
        Indexed by :func:`job_key`; columns ``rule`` (the first path component, or the file's
        stem for a job without wildcards), ``cond`` (the path's realism condition, ``""`` if
        it has none), ``s`` (wall time, s), ``cpu_time`` (CPU s), ``max_rss`` (MB), and the
        other columns of the file (the last row when a file holds repeats). Values Snakemake
        could not measure (``NA``) are NaN.
    """
    base = Path(results) / "benchmarks"
    rows = []
    for p in sorted(base.rglob("*.tsv")):
        rel = p.relative_to(base)
        frame = pd.read_csv(p, sep="\t")
        if frame.empty:
            continue
        keys = path_keys(rel.parts)
        rule = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        row = {"job": job_key(rel), "rule": rule, "cond": keys.get("cond", "")}
        rows.append({**row, **frame.iloc[-1].to_dict()})
    if not rows:
        raise ValueError(f"{base}: no benchmark files (is it a finished run's results/?)")
    out = pd.DataFrame(rows).set_index("job")
    for col in ("s", "cpu_time", "max_rss", "max_vms", "max_uss", "max_pss", "mean_load"):
        if col in out:
            out[col] = pd.to_numeric(out[col], errors="coerce")
    return out


def job_record(path: str | Path) -> dict:
    """One job record (the JSON file a job writes beside its log) as a flat row.

    Returns
    -------
    dict
        ``stage``, ``startup_cpu_s`` (CPU s the process had used when the adapter began),
        ``wall_s`` and ``cpu_s`` (the adapter's wall time and the process's CPU at its end,
        s), ``end`` (the record's modification time, s since the epoch: the job's end), and
        each part of :data:`PART_NAMES` (CPU s; NaN for a part the record does not give).

    Raises
    ------
    ValueError
        If the file is not a JSON object with ``stage``, ``startup_cpu_s``, ``wall_s`` and
        ``cpu_s``.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: not a job record (invalid JSON: {exc})") from None
    need = ("stage", "startup_cpu_s", "wall_s", "cpu_s")
    if not isinstance(data, dict) or any(k not in data for k in need):
        raise ValueError(f"{p}: not a job record (needs the keys {', '.join(need)})")
    parts = data.get("parts_cpu_s") or {}
    row = {"stage": str(data["stage"]), "end": p.stat().st_mtime}
    row.update({k: float(data[k]) for k in need[1:]})
    row.update({k: float(parts.get(k, np.nan)) for k in PART_NAMES})
    return row


def read_job_records(results: str | Path) -> pd.DataFrame:
    """Every job record under ``results/logs`` (:func:`job_record`), indexed by
    :func:`job_key`; columns :data:`RECORD_COLUMNS`. Empty when no job wrote one."""
    base = Path(results) / "logs"
    rows = {job_key(p.relative_to(base)): job_record(p) for p in sorted(base.rglob("*.json"))}
    frame = pd.DataFrame.from_dict(rows, orient="index")
    return frame.reindex(columns=list(RECORD_COLUMNS))


def read_estimate_artifacts(results: str | Path) -> pd.DataFrame:
    """Every estimates artifact under ``results/data/estimates``, one row per (job, estimator).

    Returns
    -------
    pandas.DataFrame
        Columns ``job`` (the :func:`job_key` of the estimates job that writes it: its path
        without ``estimator~``), ``estimator``, ``cond``, ``compute_cpu_s`` and
        ``scoring_cpu_s`` (CPU s the estimator and its scoring took in the job that made the
        artifact; the scoring's from the errors artifact beside it), ``rows`` (samples), ``steps`` (time steps of the estimated road, from the
        examples artifact beside it; NaN without one), ``speed_kmh``, ``dt`` (s) and
        ``mtime`` (the artifact's modification time, s since the epoch).
    """
    data = Path(results) / "data"
    rows = [_artifact_row(p, data) for p in sorted((data / "estimates").rglob("*.parquet"))]
    columns = ["job", "estimator", "cond", "compute_cpu_s", "scoring_cpu_s", "rows", "steps"]
    return pd.DataFrame(rows, columns=[*columns, "speed_kmh", "dt", "mtime"])


def _artifact_row(p: Path, data: Path) -> dict:
    """:func:`read_estimate_artifacts`' row of the artifact ``p`` under ``data``."""
    import pyarrow.parquet as pq

    from roadest import artifact_files

    rel = p.relative_to(data)
    meta = artifact_files.read_meta(str(p))
    keys = path_keys(rel.parts)
    job = [x for x in rel.with_suffix("").parts if not x.startswith("estimator~")]
    example = data / "examples" / rel.relative_to("estimates")
    errors = data / "errors" / rel.relative_to("estimates")
    scored = artifact_files.read_meta(str(errors)) if errors.exists() else {}
    steps = np.nan
    if example.exists():
        road = pq.read_table(example, columns=["road"]).column("road")
        if len(road):
            steps = len(road[0])
    return {
        "job": "/".join(job),
        "estimator": keys.get("estimator", meta.get("estimator", "")),
        "cond": keys.get("cond", ""),
        "compute_cpu_s": float(meta.get("compute_cpu_s", np.nan)),
        "scoring_cpu_s": float(scored.get("scoring_cpu_s", np.nan)),
        "rows": int(meta.get("rows", pq.read_metadata(p).num_rows)),
        "steps": steps,
        "speed_kmh": float(meta.get("speed_kmh", np.nan)),
        "dt": float(meta.get("dt", np.nan)),
        "mtime": p.stat().st_mtime,
    }


def computed_estimators(artifacts: pd.DataFrame, records: pd.DataFrame) -> dict[str, list[str]]:
    """Estimates job -> the estimators it computed in its last run: those whose estimates
    artifact was written after the job began (its record's ``end`` minus ``wall_s``, less
    :data:`WRITTEN_SLACK_S`); the others were up to date and kept. A job without a record is
    left out (the caller counts every artifact it wrote)."""
    out = {}
    for job, arts in artifacts.groupby("job"):
        if job not in records.index:
            continue
        rec = records.loc[job]
        start = float(rec["end"]) - float(rec["wall_s"]) - WRITTEN_SLACK_S
        out[job] = sorted(arts.loc[arts["mtime"] >= start, "estimator"])
    return out


def du_mb(path: Path) -> float:
    """Size of the files under ``path``, MB."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 2**20
