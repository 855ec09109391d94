"""The exit hook's records (hook/sitecustomize.py: one JSON line per Python process of a
measured run) and what they give: each job's exact CPU and peak memory."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from .results import job_key

COLUMNS = ["pid", "ppid", "argv", "cpu_s", "children_cpu_s", "maxrss_mb", "rule", "job"]


def read_proclog(path: str | Path) -> pd.DataFrame:
    """The exit hook's records (one JSON line per Python process of a run).

    Returns
    -------
    pandas.DataFrame
        ``pid``, ``ppid``, ``argv``, ``cpu_s`` (its own user + system CPU up to its exit
        handlers, s), ``children_cpu_s``, ``maxrss_mb`` (its peak resident memory, MB:
        ``VmHWM`` where recorded, else ``ru_maxrss``), ``rule`` (a Snakemake script job's
        rule, else None), ``job`` (its :func:`~roadest_bench.results.job_key`, from its log
        path, else ``""``) and ``reaped`` (child pid -> the child's CPU s, as the process
        reaped it). Empty if the file does not exist.
    """
    p = Path(path)
    if not p.is_file():
        return pd.DataFrame(columns=[*COLUMNS, "reaped"])
    rows = []
    for line in p.read_text().splitlines():
        if not line.strip():
            continue
        r = json.loads(line)
        logs = [x for x in r.get("log") or [] if "logs/" in x]
        r["job"] = job_key(logs[0].split("logs/", 1)[1]) if logs else ""
        r["reaped"] = {int(k): float(v) for k, v in (r.get("reaped") or {}).items()}
        if r.get("hwm_mb") is not None:  # ru_maxrss also holds the peak from before the exec
            r["maxrss_mb"] = r["hwm_mb"]
        rows.append(r)
    return pd.DataFrame(rows).reindex(columns=[*COLUMNS, "reaped"])


def reaped_by(proc: pd.DataFrame, pid: int) -> dict[int, float]:
    """Child pid -> CPU s of the children process ``pid`` reaped (empty if it has no record)."""
    rows = proc[proc["pid"] == pid]
    return dict(rows["reaped"].iloc[0]) if len(rows) else {}


def job_cpu(proc: pd.DataFrame, main_pid: int) -> dict[str, float]:
    """Job -> its whole CPU s: the rusage of the process Snakemake (pid ``main_pid``) started
    for the job and reaped (the shell and the script's Python, from start to exit), found
    by the script's pid or its parent's; a job whose process it did not record gets the
    script's own figure (up to its exit handlers)."""
    reaped = reaped_by(proc, main_pid)
    out: dict[str, float] = {}
    for _, r in proc[proc["job"] != ""].iterrows():
        cpu = reaped.get(int(r["pid"]), reaped.get(int(r["ppid"])))
        if cpu is None:
            cpu = float(r["cpu_s"]) + float(r["children_cpu_s"])
        out[r["job"]] = out.get(r["job"], 0.0) + cpu
    return out


def job_peak(proc: pd.DataFrame) -> dict[str, float]:
    """Job -> the peak resident memory of its script's Python (``VmHWM``, MB)."""
    jobs = proc[proc["job"] != ""]
    return jobs["maxrss_mb"].groupby(jobs["job"]).max().to_dict()
