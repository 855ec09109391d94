"""roadest benchmarks (``make bench``): measures, then rewrites benchmarks/README.md.

One run measures what issue 16 (performance) and issue 13 (the realism study's cost) ask:

1. Per estimates job (one job per cell's shard runs every estimator): its overhead, the job's
   CPU (``cpu_time`` of its Snakemake benchmark file) minus the CPU its estimators took
   inside it (``roadest.compute_cpu_s`` in their estimates artifacts' metadata), and the same
   overhead with the per-sample estimator figures of section 4 as a cross-check.
2. The whole study from clean (``snakemake --profile profiles/default -j2 tables`` in a
   scratch copy of the working tree): wall time, CPU of Snakemake and all its jobs (the
   rusage ``os.wait4`` returns for the snakemake process, which includes every descendant it
   waited for), the estimators' compute, their ratios, CPU by stage, the realism study's
   share, peak job memory, size of results/.
3. The no-op re-run: the Makefile's ``tables`` recipe (flock, stale locks removed, snakemake)
   when nothing changed, median of 3.
4. Each estimator's cost per sample on the benchmark's batch, and ``vehicle.simulate``
   against per-sample ``scipy.signal.lsim``.
5. Scale: the study's CPU at 500, 2000 and 5000 samples per cell on a reduced cell set, and
   one cell's cost and peak memory at road lengths of 140, 560 and 2240 m.
6. The machine: cores, CPU model, load average, Python and package versions, git commit.

Snakemake's benchmark files sample a job's CPU and memory (every 0.5 s for 15 s, every 30 s
after that) and miss what the job spends after the last sample, its interpreter's exit
included. So every Python process of a measured run also records itself at exit (a
``sitecustomize`` hook the script writes into the scratch copy, on PYTHONPATH only for the
measured runs): its peak memory (VmHWM), its job's log, and, with ``os.waitpid`` wrapped in
``os.wait4``, the rusage of each child it reaped. The exact CPU of a job is then the rusage of
the process Snakemake started for it (shell and script, start to exit), reported beside the
benchmark file's figure; Snakemake's own CPU is the study's minus its children's.

The in-process figures (section 4) are measured in the jobs' environment (one BLAS thread,
``roadest.design.JOB_ENVIRONMENT``: the script re-executes itself with it); Snakemake runs with
the caller's environment.

Usage: ``python benchmarks/run.py [--skip-study] [--skip-scale] [--config OVERLAY]``
(``--help`` for the sizes of the scale runs and the estimator batch).
"""

from __future__ import annotations

import argparse
import ast
import copy
import datetime
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from importlib import metadata as importlib_metadata
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.signal

ROOT = Path(__file__).resolve().parent.parent
WORK = ROOT / "benchmarks" / "work"
COPY = (
    "Snakefile",
    "workflow",
    "scripts",
    "config",
    "profiles",
    "tests/config",
    "Makefile",
    "environment.txt",
    "pyproject.toml",
)
"""What a scratch copy of the project holds (the working tree as it is, caches left out)."""
SPEED = 15.0  # m/s, the benchmark batch's speed (54 km/h)
DT = 1e-3  # s
DX = 0.05  # m
BATCH_LENGTH = 140.0  # m: 100 m evaluated and 20 m margins, as the study's runs
SNR_DB = 9.5
VARIATION = 0.6  # +-60 % uniform on m1, k1, c1
ENV_MARK = "ROADEST_BENCH_JOB_ENV"
ENV_ORIGINAL = "ROADEST_BENCH_ORIGINAL_ENV"
PROCLOG_VAR = "ROADEST_BENCH_PROCLOG"
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
PACKAGES = ("numpy", "scipy", "pandas", "pyarrow", "scikit-learn", "snakemake", "psutil")
SCALE_CELL = {"road": "C", "param": "mkc", "var_pct": 60, "speed_kmh": 54, "snr_db": 9.5}
"""The reduced cell set's cell (the figure cell of the default config), one per condition."""
LENGTH_MARGIN_M = 20.0
LOAD_WARNING = 1.0
"""A 1-minute load average above this at the start makes the README warn."""
NONLINEAR = 0.25
"""A growth ratio more than this fraction away from the linear one is called not linear."""

TARGETS = {
    "overhead_median_s": 0.5,
    "cpu_ratio": 1.3,
    "wall_cpu_ratio": 0.55,
    "realism_share": 0.25,
    "peak_rss_mb": 1500.0,
    "noop_s": 3.0,
    "simulate_speedup": 20.0,
    "ms_per_sample": {"adaptive": 4.0, "ica": 4.0},
    "adaptive_issue14_ms": 10.0,
}
"""Targets of issue 16 (and issue 14: ``adaptive`` <= 10 ms per sample; issue 13: the
realism study adds at most 25 % to the default study's CPU)."""

HOOK = '''"""Written by roadest's benchmarks/run.py into its scratch copy of the project (on
PYTHONPATH for the measured runs only). Every Python process appends one JSON line to the
file ${var} at exit: its own CPU time and peak memory (VmHWM), its Snakemake job's log (a
script job), and the CPU time of every child it reaped (os.waitpid is wrapped to call os.wait4,
which returns the child's rusage: the child's whole life and its descendants')."""

import atexit
import os
import sys

_PATH = os.environ.get("{var}")
_REAPED = {{}}


def _waitpid_rusage(pid, options):
    got, status, usage = os.wait4(pid, options)
    if got:
        _REAPED[got] = usage.ru_utime + usage.ru_stime
    return got, status


def _record():
    import json
    import resource
    import time

    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    smk = getattr(sys.modules.get("__main__"), "snakemake", None)
    try:
        rule, log = smk.rule, [str(p) for p in smk.log]
    except Exception:
        rule, log = None, []
    hwm = None  # the peak of this program's own memory (ru_maxrss keeps the pre-exec one's)
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    hwm = int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        pass
    row = {{
        "pid": os.getpid(),
        "ppid": os.getppid(),
        "argv": [str(a) for a in sys.argv[:2]],
        "cpu_s": me.ru_utime + me.ru_stime,
        "children_cpu_s": kids.ru_utime + kids.ru_stime,
        "maxrss_mb": me.ru_maxrss / 1024.0,
        "hwm_mb": hwm,
        "rule": rule,
        "log": log,
        "reaped": _REAPED,
        "end": time.time(),
    }}
    fd = os.open(_PATH, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, (json.dumps(row) + "\\n").encode())
    finally:
        os.close(fd)


if _PATH:
    os.waitpid = _waitpid_rusage
    atexit.register(_record)
'''


# ---- pure helpers: benchmark files, artifacts, logs, process records --------------------


def path_keys(parts: Iterable[str]) -> dict[str, str]:
    """The ``key~value`` components of a results path as a dict (``cond~paper`` ->
    ``{"cond": "paper"}``); other components are left out."""
    return dict(p.split("~", 1) for p in parts if "~" in p)


def job_key(rel: str | Path) -> str:
    """A job's key: its benchmark or log path relative to ``results/benchmarks`` or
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
        row = frame.iloc[-1].to_dict()
        keys = path_keys(rel.parts)
        rule = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        rows.append({"job": job_key(rel), "rule": rule, "cond": keys.get("cond", ""), **row})
    if not rows:
        raise ValueError(f"{base}: no benchmark files (is it a finished run's results/?)")
    out = pd.DataFrame(rows).set_index("job")
    for col in ("s", "cpu_time", "max_rss", "max_vms", "max_uss", "max_pss", "mean_load"):
        if col in out:
            out[col] = pd.to_numeric(out[col], errors="coerce")
    return out


def read_estimate_artifacts(results: str | Path) -> pd.DataFrame:
    """Every estimates artifact under ``results/data/estimates``, one row per (job, estimator).

    Returns
    -------
    pandas.DataFrame
        Columns ``job`` (the :func:`job_key` of the estimates job that writes it: its path
        without ``estimator~``), ``estimator``, ``cond``, ``compute_cpu_s`` (CPU s the
        estimator took in the job that made the artifact), ``rows`` (samples), ``steps`` (time
        steps of the estimated road, from the examples artifact beside it; NaN without one),
        ``speed_kmh`` and ``dt`` (s).
    """
    import pyarrow.parquet as pq

    from roadest import io

    data = Path(results) / "data"
    rows = []
    for p in sorted((data / "estimates").rglob("*.parquet")):
        rel = p.relative_to(data)
        meta = io.read_meta(str(p))
        keys = path_keys(rel.parts)
        job = [x for x in rel.with_suffix("").parts if not x.startswith("estimator~")]
        example = data / "examples" / rel.relative_to("estimates")
        steps = np.nan
        if example.exists():
            road = pq.read_table(example, columns=["road"]).column("road")
            if len(road):
                steps = len(road[0])
        rows.append(
            {
                "job": "/".join(job),
                "estimator": keys.get("estimator", meta.get("estimator", "")),
                "cond": keys.get("cond", ""),
                "compute_cpu_s": float(meta.get("compute_cpu_s", np.nan)),
                "rows": int(meta.get("rows", pq.read_metadata(p).num_rows)),
                "steps": steps,
                "speed_kmh": float(meta.get("speed_kmh", np.nan)),
                "dt": float(meta.get("dt", np.nan)),
            }
        )
    columns = ["job", "estimator", "cond", "compute_cpu_s", "rows", "steps", "speed_kmh", "dt"]
    return pd.DataFrame(rows, columns=columns)


TO_ESTIMATE = re.compile(r"to estimate: (\[[^\]]*\])")


def computed_estimators(log_text: str) -> list[str] | None:
    """The estimators an estimates job computed, from its log's ``to estimate: [...]`` line
    (make_estimates.py writes it; the others were up to date and kept), or None if the log
    has no such line."""
    found = TO_ESTIMATE.findall(log_text)
    if not found:
        return None
    return [str(x) for x in ast.literal_eval(found[-1])]


def read_computed(results: str | Path, jobs: Iterable[str]) -> dict[str, list[str] | None]:
    """:func:`computed_estimators` of each estimates job's log (``results/logs/<job>.log``);
    None for a job whose log is missing or has no such line."""
    out = {}
    for job in jobs:
        p = Path(results) / "logs" / f"{job}.log"
        out[job] = computed_estimators(p.read_text(errors="replace")) if p.exists() else None
    return out


STARTUP = re.compile(r"start-up ([0-9.]+) CPU s")
PARTS = re.compile(
    r"CPU s: reading ([0-9.]+), the true road's band-pass ([0-9.]+), estimating ([0-9.]+),"
    r" scoring ([0-9.]+), writing ([0-9.]+)"
)
PART_NAMES = ("startup", "reading", "truth_bandpass", "estimating", "scoring", "writing")


def job_parts(log_text: str) -> dict[str, float]:
    """A job's CPU by part from its log (scripts/_adapter.py writes the start-up on the first
    line, make_estimates.py the other parts on its last lines), s; NaN where a part is not
    logged (other stages log only the start-up)."""
    out = dict.fromkeys(PART_NAMES, np.nan)
    if m := STARTUP.search(log_text):
        out["startup"] = float(m.group(1))
    if found := PARTS.findall(log_text):
        out.update(zip(PART_NAMES[1:], map(float, found[-1])))
    return out


def read_job_parts(results: str | Path, jobs: Iterable[str]) -> pd.DataFrame:
    """:func:`job_parts` of each job's log (``results/logs/<job>.log``), indexed by job."""
    rows = {}
    for job in jobs:
        p = Path(results) / "logs" / f"{job}.log"
        rows[job] = job_parts(p.read_text(errors="replace")) if p.exists() else job_parts("")
    return pd.DataFrame.from_dict(rows, orient="index", columns=list(PART_NAMES))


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
        :func:`read_benchmarks`.
    artifacts : pandas.DataFrame
        :func:`read_estimate_artifacts`.
    computed : mapping, optional
        Job -> the estimators it computed (:func:`read_computed`); a job missing or None
        counts every estimator whose artifact it wrote (so in a run from clean: all).
    exact_cpu : mapping, optional
        Job -> its process's CPU s from the exit hook (:func:`job_cpu`).

    Returns
    -------
    pandas.DataFrame
        Indexed by job: ``cond``, ``cpu_time`` (benchmark file, CPU s), ``compute_s`` (sum of
        ``compute_cpu_s`` of the estimators it computed), ``overhead_s`` (their difference),
        ``rows`` (samples), ``steps``, ``computed`` (the estimators, comma-separated),
        ``n_computed``; with ``exact_cpu`` also ``cpu_exact`` and ``overhead_exact_s``.
    """
    est = bench[bench["rule"] == "estimates"]
    computed = computed or {}
    rows = []
    for job, b in est.iterrows():
        arts = artifacts[artifacts["job"] == job]
        names = computed.get(job)
        done = arts if names is None else arts[arts["estimator"].isin(names)]
        row = {
            "job": job,
            "cond": b["cond"],
            "cpu_time": b["cpu_time"],
            "compute_s": float(done["compute_cpu_s"].sum()),
            "rows": int(arts["rows"].max()) if len(arts) else 0,
            "steps": float(arts["steps"].max()) if len(arts) else np.nan,
            "computed": ",".join(sorted(done["estimator"])),
            "n_computed": len(done),
        }
        row["overhead_s"] = row["cpu_time"] - row["compute_s"]
        if exact_cpu is not None:
            row["cpu_exact"] = exact_cpu.get(job, np.nan)
            row["overhead_exact_s"] = row["cpu_exact"] - row["compute_s"]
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


def read_proclog(path: str | Path) -> pd.DataFrame:
    """The exit hook's records (one JSON line per Python process of a run).

    Returns
    -------
    pandas.DataFrame
        ``pid``, ``ppid``, ``argv``, ``cpu_s`` (its own user + system CPU up to its exit
        handlers, s), ``children_cpu_s``, ``maxrss_mb`` (its peak resident memory, MB:
        ``VmHWM`` where recorded, else ``ru_maxrss``), ``rule`` (a Snakemake script job's
        rule, else None), ``job`` (its :func:`job_key`, from its log path, else ``""``) and
        ``reaped`` (child pid -> the child's CPU s, as the process reaped it). Empty if the
        file does not exist.
    """
    cols = ["pid", "ppid", "argv", "cpu_s", "children_cpu_s", "maxrss_mb", "rule", "job"]
    p = Path(path)
    if not p.is_file():
        return pd.DataFrame(columns=[*cols, "reaped"])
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
    return pd.DataFrame(rows).reindex(columns=[*cols, "reaped"])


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


def growth(values: Mapping[float, float]) -> dict[float, float]:
    """Each value over the value at the smallest key (1 for the smallest)."""
    if not values:
        return {}
    base = values[min(values)]
    return {k: v / base if base else np.nan for k, v in values.items()}


def is_linear(ratio: float, expected: float, tol: float = NONLINEAR) -> bool:
    """True if a measured growth ``ratio`` is within ``tol`` (a fraction) of ``expected``."""
    return bool(abs(ratio / expected - 1.0) <= tol)


def du_mb(path: Path) -> float:
    """Size of the files under ``path``, MB."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 2**20


# ---- the benchmark batch: simulate and the estimators ----------------------------------


def _timed(func, *args, **kwargs):
    t0, c0 = time.perf_counter(), time.process_time()
    out = func(*args, **kwargs)
    return out, time.perf_counter() - t0, time.process_time() - c0


def _median_time(func, repeats: int, *args, **kwargs) -> dict:
    """First-call wall time and the medians (wall and CPU, s) of ``repeats`` further calls."""
    _, first, _ = _timed(func, *args, **kwargs)
    runs = [_timed(func, *args, **kwargs)[1:] for _ in range(repeats)]
    return {
        "first_s": first,
        "wall_s": float(np.median([r[0] for r in runs])),
        "cpu_s": float(np.median([r[1] for r in runs])),
    }


def batch(n_samples: int, length: float, seed: int = 2024):
    """Class C roads, paper's car with m1, k1, c1 uniform +-60 %: the road on the time grid,
    the cars (one per sample) and the generator for the noise."""
    from roadest import iso8608, vehicle

    rng = np.random.default_rng(seed)
    prof = iso8608.taper(iso8608.profile("C", length, DX, rng, n_profiles=n_samples), DX, 5.0)
    road = vehicle.road_to_time(prof, DX, SPEED, DT)
    nominal = vehicle.PAPER_CAR
    u = rng.uniform(-1, 1, size=(3, n_samples))
    car = nominal.replace(
        m1=nominal.m1 * (1 + VARIATION * u[0]),
        k1=nominal.k1 * (1 + VARIATION * u[1]),
        c1=nominal.c1 * (1 + VARIATION * u[2]),
    )
    return road, car, rng


def bench_simulate(n_samples: int, repeats: int = 5) -> dict:
    """``vehicle.simulate`` on the whole batch against per-sample ``scipy.signal.lsim``.

    Both are timed (wall) as the median of ``repeats`` runs after a first one (lsim on 20
    samples, scaled); the first call of simulate is reported too: it pays for the first touch
    of its output memory.
    """
    from roadest import vehicle

    road, car, _ = batch(n_samples, 100.0)
    sim = _median_time(vehicle.simulate, repeats, car, road, DT)
    n_ref = min(n_samples, 20)
    t = np.arange(road.shape[1]) * DT
    systems = [vehicle.state_space(car.take(i)) for i in range(n_ref)]

    def lsim_route():
        for i, ss in enumerate(systems):
            scipy.signal.lsim(ss, road[i], t)

    t_lsim = _median_time(lsim_route, repeats)["wall_s"] / n_ref * n_samples
    return {
        "samples": n_samples,
        "steps": road.shape[1],
        "simulate_s": sim["wall_s"],
        "simulate_first_s": sim["first_s"],
        "lsim_s": t_lsim,
        "lsim_timed_samples": n_ref,
        "repeats": repeats,
        "ratio": t_lsim / sim["wall_s"],
        "ratio_first": t_lsim / sim["first_s"],
    }


def bench_estimators(n_samples: int, repeats: int = 2) -> list[dict]:
    """Each registered estimator on the benchmark batch (class C, 15 m/s, 140 m runs, dt 1 ms,
    9.5 dB on a1, a2 and deflection, the paper's car +-60 % on m1, k1, c1): the median of
    ``repeats`` calls after a first one, wall and CPU; an estimator that reuses another's
    fits is also timed with them, as the workflow runs it."""
    from roadest import estimators, noise, vehicle

    road, car, rng = batch(n_samples, BATCH_LENGTH)
    res = vehicle.simulate(car, road, DT)
    observed = {k: noise.add_noise(v, SNR_DB, rng) for k, v in res.sensors().items()}
    nominal = vehicle.PAPER_CAR
    rows = []

    def row(name, label, timing, with_fits):
        return {
            "estimator": name,
            "label": label,
            "with_fits": with_fits,
            "samples": n_samples,
            "steps": road.shape[1],
            "wall_s": timing["wall_s"],
            "cpu_s": timing["cpu_s"],
            "ms_per_sample": 1e3 * timing["cpu_s"] / n_samples,
            "wall_ms_per_sample": 1e3 * timing["wall_s"] / n_samples,
        }

    for name in estimators.NAMES:
        est = estimators.get(name)
        truth = road if est.oracle else None
        args = (name, observed, DT, SPEED, nominal, truth)
        timing = _median_time(estimators.estimate_with_info, repeats, *args)
        rows.append(row(name, name, timing, False))
        if est.fit_from is not None:  # as the workflow runs it: with the other estimator's fits
            fit = estimators.estimate_with_info(est.fit_from, observed, DT, SPEED, nominal)[1]
            timing = _median_time(estimators.estimate_with_info, repeats, *args, fit=fit)
            label = f"{name} with {est.fit_from}'s fits (as the workflow runs it)"
            rows.append(row(name, label, timing, True))
    return rows


def workflow_ms(est_rows: Sequence[Mapping]) -> dict[str, float]:
    """Estimator -> CPU ms per sample as the workflow runs it (with another estimator's fits
    where it reuses them)."""
    out = {}
    for r in est_rows:
        if r["with_fits"] or r["estimator"] not in out:
            out[r["estimator"]] = r["ms_per_sample"]
    return out


# ---- what the libraries cost to import ---------------------------------------------------

STARTUP_IMPORTS = {
    "interpreter": "pass",
    "every job (roadest.io: numpy, pyarrow)": "from roadest import io",
    "an estimates job": "import _adapter; from roadest import estimators, io;"
    " from roadest.pipeline import estimation, jobs; import scipy.signal, sklearn.decomposition",
    "scipy.signal": "import scipy.signal",
    "scikit-learn": "import sklearn.decomposition",
}
"""Imports timed in fresh processes: the estimates adapter's with the two libraries its
library loads (scipy.signal for scoring and the estimators, scikit-learn for ``ica``'s
FastICA), and each of those alone."""


def bench_imports(repeats: int = 3) -> dict[str, float]:
    """Median CPU (user + system, s) of a fresh ``python -c`` running each of
    :data:`STARTUP_IMPORTS`, with scripts/ on the path, in this process's environment (the
    jobs' one)."""
    import resource

    env = {**os.environ, "PYTHONPATH": str(ROOT / "scripts")}
    out = {}
    for name, code in STARTUP_IMPORTS.items():
        runs = []
        for _ in range(repeats):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=ROOT)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            runs.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        out[name] = float(np.median(runs))
    return out


# ---- runs of the workflow in scratch copies ---------------------------------------------


def copy_project(dest: Path) -> Path:
    """The working tree's workflow, library, configs and Makefile in ``dest`` (made afresh),
    with the exit hook in ``dest/.bench-hook``."""
    if dest.exists():
        shutil.rmtree(dest)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", ".snakemake", ".pytest_cache")
    for item in COPY:
        src = ROOT / item
        (dest / item).parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dest / item, ignore=ignore)
        elif src.exists():
            shutil.copy2(src, dest / item)
    hook = dest / ".bench-hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(HOOK.format(var=PROCLOG_VAR))
    return dest


def _cpu_busy() -> float:
    """Busy CPU seconds of the whole machine since boot (all processes), from /proc/stat."""
    try:
        with open("/proc/stat") as fh:
            fields = fh.readline().split()[1:]
    except OSError:
        return float("nan")
    ticks = [int(x) for x in fields]
    idle = ticks[3] + (ticks[4] if len(ticks) > 4 else 0)
    return (sum(ticks[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def user_environment(environ: Mapping[str, str]) -> dict[str, str]:
    """``environ`` as the user had it before this script set the jobs' environment for its
    own measurements (so Snakemake starts as ``make tables`` starts it)."""
    env = dict(environ)
    for key, value in json.loads(env.pop(ENV_ORIGINAL, "{}")).items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    env.pop(ENV_MARK, None)
    return env


def run_measured(cmd: Sequence[str], cwd: Path, name: str, hook: bool = True) -> dict:
    """Run ``cmd`` in ``cwd`` (output to ``cwd/bench-logs/name.{out,err}``) and measure it:
    wall time, and the CPU of the process and every descendant it waited for (the rusage
    ``os.wait4`` returns), the machine's busy CPU over the same time, the load average before.
    With ``hook``, every Python process of the run records its exit (``cwd/bench-logs/
    name.proc.jsonl``)."""
    logs = cwd / "bench-logs"
    logs.mkdir(exist_ok=True)
    env = user_environment(os.environ)
    proclog = logs / f"{name}.proc.jsonl"
    if hook:
        proclog.unlink(missing_ok=True)
        env["PYTHONPATH"] = os.pathsep.join(
            [str(cwd / ".bench-hook"), *filter(None, [env.get("PYTHONPATH")])]
        )
        env[PROCLOG_VAR] = str(proclog)
    load = os.getloadavg()
    busy0 = _cpu_busy()
    t0 = time.perf_counter()
    with open(logs / f"{name}.out", "w") as out, open(logs / f"{name}.err", "w") as err:
        proc = subprocess.Popen(list(cmd), cwd=cwd, env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    result = {
        "cmd": " ".join(cmd),
        "returncode": proc.returncode,
        "pid": proc.pid,
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "user_s": usage.ru_utime,
        "system_s": usage.ru_stime,
        "machine_cpu_s": _cpu_busy() - busy0,
        "load_before": load,
        "proclog": str(proclog) if hook else None,
        "stdout": str(logs / f"{name}.out"),
        "stderr": str(logs / f"{name}.err"),
    }
    if proc.returncode != 0:
        tail = (logs / f"{name}.err").read_text(errors="replace")[-3000:]
        raise RuntimeError(f"{result['cmd']} (in {cwd}) failed ({proc.returncode}):\n{tail}")
    return result


def snakemake_cmd(overlays: Sequence[Path], target: str = "tables", jobs: int = 2) -> list[str]:
    """The study's command, as ``make tables`` runs it (with ``--configfile`` overlays)."""
    cmd = [str(Path(sys.executable).with_name("snakemake")), "--profile", "profiles/default"]
    if overlays:  # one option with every file: a repeated --configfile keeps the last only
        cmd += ["--configfile", *(str(o) for o in overlays)]
    return cmd + [f"-j{jobs}", target]


def make_tables_cmd(overlays: Sequence[Path]) -> list[str]:
    """The Makefile's ``tables`` recipe in a scratch copy, with this checkout's virtualenv
    (``VENV``; its stamp is never remade, ``-o``) and, with overlays, ``SNAKEMAKE`` with
    their ``--configfile`` options."""
    venv = Path(sys.executable).parent.parent
    cmd = ["make", "--no-print-directory", "-o", str(venv / ".installed"), f"VENV={venv}"]
    if overlays:
        smk = snakemake_cmd(overlays)[:-2]  # without -j and the target: the recipe adds them
        cmd.append("SNAKEMAKE=" + " ".join(smk))
    return cmd + ["tables"]


def analyse_run(work: Path, run: dict) -> dict:
    """Everything a finished run's ``results/`` and exit records tell (sections 1 and 2).

    A job without an exit record (none is expected) keeps its benchmark file's ``cpu_time``
    as its exact CPU; ``exact_missing`` counts them.
    """
    results = work / "results"
    bench = read_benchmarks(results)
    arts = read_estimate_artifacts(results)
    proc = read_proclog(run["proclog"]) if run.get("proclog") else read_proclog("")
    exact, missing = None, 0
    if len(proc):
        recorded = job_cpu(proc, run["pid"])
        missing = sum(j not in recorded for j in bench.index)
        exact = {j: recorded.get(j, float(bench.loc[j, "cpu_time"])) for j in bench.index}
    est_jobs = bench.index[bench["rule"] == "estimates"]
    jobs = estimates_jobs(bench, arts, read_computed(results, est_jobs), exact)
    reaped = reaped_by(proc, run["pid"])  # Snakemake's children: the jobs and any other
    peak = job_peak(proc) if len(proc) else {}
    return {
        "bench": bench,
        "artifacts": arts,
        "jobs": jobs,
        "proc": proc,
        "stages": stage_table(bench, exact, peak or None),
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
        "results_mb": du_mb(results),
        "data_mb": {p.name: du_mb(p) for p in sorted((results / "data").iterdir()) if p.is_dir()},
        "parts": read_job_parts(results, bench.index),
        "realism": realism_share(bench),
        "realism_exact": realism_share(bench.assign(cpu_exact=pd.Series(exact)), "cpu_exact")
        if exact
        else None,
    }


def bench_study(work: Path, overlays: Sequence[Path], noop_repeats: int = 3) -> dict:
    """Sections 1 to 3: the study from clean in a scratch copy, then the no-op re-runs."""
    copy_project(work)
    run = run_measured(snakemake_cmd(overlays), work, "study")
    out = {"run": run, **analyse_run(work, run)}
    noops = []
    for i in range(noop_repeats):
        r = run_measured(make_tables_cmd(overlays), work, f"noop{i}", hook=False)
        text = Path(r["stdout"]).read_text() + Path(r["stderr"]).read_text()
        r["nothing_to_do"] = "Nothing to be done" in text
        noops.append(r)
    out["noop"] = noops
    return out


def scale_overlay(
    base: Mapping, conditions: Sequence[str], n_samples: int, shard_size: int, **extra
) -> dict:
    """An overlay that reduces every study of ``base`` (the merged config) to the cell
    :data:`SCALE_CELL` under each of ``conditions``, with ``n_samples`` per cell in shards of
    ``shard_size`` (and any further top-level keys in ``extra``)."""
    unknown = [c for c in conditions if c != "paper" and c not in (base.get("conditions") or {})]
    if unknown:
        raise ValueError(f"scale conditions {unknown} are not conditions of the config")
    cell = {
        "road_classes": [SCALE_CELL["road"]],
        "parameters": [SCALE_CELL["param"]],
        "variations_pct": [SCALE_CELL["var_pct"]],
        "speeds_kmh": [SCALE_CELL["speed_kmh"]],
        "snr_db": [SCALE_CELL["snr_db"]],
    }
    studies = {name: copy.deepcopy(cell) for name in base["studies"]}
    realism = "realism" if "realism" in studies else next(iter(studies))
    studies[realism]["conditions"] = list(conditions)
    for name in studies:
        if name != realism:
            studies[name]["conditions"] = ["paper"]
    figure = {k: SCALE_CELL[k] for k in ("param", "var_pct", "speed_kmh", "snr_db")}
    return {
        "n_samples": n_samples,
        "shard_size": shard_size,
        "studies": studies,
        "figure_cell": figure,
        **extra,
    }


def merged_config(project: Path, overlays: Sequence[Path]) -> dict:
    """The project's config/config.yaml with the overlays merged over it, as Snakemake does."""
    from roadest import config

    cfg = config.read_yaml(project / "config" / "config.yaml")
    for o in overlays:
        cfg = config.merge(cfg, config.read_yaml(o))
    return cfg


def scale_summary(run: dict, a: dict) -> dict:
    """What the scale tables need of one run (``run``: :func:`run_measured`; ``a``:
    :func:`analyse_run`)."""
    jobs = a["jobs"]
    return {
        "run": run,
        "stages": a["stages"],
        "samples": a["samples"],
        "compute_s": a["compute_s"],
        "jobs_cpu_s": a["jobs_cpu_s"],
        "jobs_exact_s": a["jobs_exact_s"],
        "peak_rss_mb": a["peak_rss_mb"],
        "peak_rss_exact_mb": a["peak_rss_exact_mb"],
        "jobs": len(a["bench"]),
        "estimates_jobs": len(jobs),
        "overhead_median_s": float(jobs["overhead_s"].median()),
        "overhead_exact_median_s": float(jobs["overhead_exact_s"].median())
        if "overhead_exact_s" in jobs
        else np.nan,
        "results_mb": a["results_mb"],
    }


def bench_scale_run(work: Path, overlays: Sequence[Path], overlay: dict, keep: bool) -> dict:
    """One scale run from clean in ``work`` with ``overlay`` over ``overlays``."""
    import yaml

    copy_project(work)
    path = work / "bench-scale.yaml"
    path.write_text(yaml.safe_dump(overlay, sort_keys=False))
    run = run_measured(snakemake_cmd([*overlays, path]), work, "scale")
    out = scale_summary(run, analyse_run(work, run))
    if not keep:
        shutil.rmtree(work)
    return out


def bench_scale(
    work: Path,
    overlays: Sequence[Path],
    samples: Sequence[int],
    shard_size: int,
    conditions: Sequence[str],
    lengths: Sequence[float],
    length_samples: int,
    keep: bool,
) -> dict:
    """Section 5: the reduced cell set at each of ``samples`` per cell, and the paper's cell
    at each evaluated road length in ``lengths`` (margins of 20 m on top)."""
    base = merged_config(ROOT, overlays)
    by_n, by_length = {}, {}
    for n in samples:
        print(f"  scale: {n} samples per cell ...", flush=True)
        ov = scale_overlay(base, conditions, n, shard_size)
        by_n[n] = bench_scale_run(work / f"scale-n{n}", overlays, ov, keep)
        print(f"    {by_n[n]['run']['cpu_s']:.0f} CPU s", flush=True)
    for length in lengths:
        total = length + 2 * LENGTH_MARGIN_M
        print(f"  scale: {total:g} m roads ...", flush=True)
        ov = scale_overlay(
            base,
            ["paper"],
            length_samples,
            length_samples,
            road_length_m=length,
            margin_m=LENGTH_MARGIN_M,
        )
        by_length[total] = bench_scale_run(work / f"scale-L{total:g}", overlays, ov, keep)
        print(f"    {by_length[total]['run']['cpu_s']:.0f} CPU s", flush=True)
    return {
        "by_n": by_n,
        "by_length": by_length,
        "shard_size": shard_size,
        "conditions": list(conditions),
        "length_samples": length_samples,
    }


# ---- the machine ------------------------------------------------------------------------


def machine() -> dict:
    """Cores, CPU model, memory, load average now, Python and package versions, git commit."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = importlib_metadata.version(pkg)
        except importlib_metadata.PackageNotFoundError:
            versions[pkg] = "absent"

    def git(*args) -> str:
        proc = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
        return proc.stdout.strip() if proc.returncode == 0 else "unknown"

    changed = [x for x in git("status", "--porcelain", "--untracked-files=no").splitlines() if x]
    return {
        "cores": os.cpu_count(),
        "cpu_model": model,
        "memory_gib": os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30,
        "arch": platform.machine(),
        "python": platform.python_version(),
        "versions": versions,
        "commit": git("rev-parse", "--short=12", "HEAD"),
        "modified_files": len(changed),
        "load": os.getloadavg(),
        "date": datetime.datetime.now().isoformat(timespec="minutes"),
    }


# ---- the README ---------------------------------------------------------------------------


def _ok(value: float, limit: float) -> str:
    if not np.isfinite(value):
        return "not measured"
    return "met" if value <= limit else "**missed**"


def _fmt_load(load) -> str:
    return " / ".join(f"{x:.2f}" for x in load)


def render(report: dict) -> str:
    """benchmarks/README.md from a report (:func:`main` collects it)."""
    m, sim, est = report["machine"], report["simulate"], report["estimators"]
    study, scale = report.get("study"), report.get("scale")
    lines = [
        "# roadest benchmarks",
        "",
        f"Measured by `make bench` (`{report['command']}`) on {m['date']}.",
        "",
        "## The machine",
        "",
        f"{m['cores']} cores ({m['cpu_model']}, {m['arch']}), {m['memory_gib']:.0f} GiB memory;"
        f" Python {m['python']}, "
        + ", ".join(f"{k} {v}" for k, v in m["versions"].items())
        + f"; git commit {m['commit']}"
        + (
            f" with {m['modified_files']} modified tracked files (the working tree as it was was measured)"
            if m["modified_files"]
            else ""
        )
        + f". Load average (1 / 5 / 15 min) at the start: {_fmt_load(m['load'])}.",
        "",
    ]
    if m["load"][0] > LOAD_WARNING:
        lines += [
            f"**Warning: the 1-minute load average was {m['load'][0]:.2f} at the start (above"
            f" {LOAD_WARNING:.1f}): other processes shared the machine, so wall times (and, through"
            " contention for caches and memory, CPU times) are not to be trusted.**",
            "",
        ]
    if report.get("config"):
        lines += [
            f"**The study and the scale runs used the overlay `{report['config']}` over the"
            " default config: not the default study.**",
            "",
        ]
    # ---- section 1 and 2
    if study is None:
        lines += [
            "## The study",
            "",
            "Not measured in this run (`--skip-study`).",
            "",
        ]
    else:
        lines += _study_lines(study, est, report)
    lines += _estimator_lines(sim, est)
    if scale is None:
        lines += ["## Scale", "", "Not measured in this run (`--skip-scale`).", ""]
    else:
        lines += _scale_lines(scale, report)
    lines += [*PROFILING.splitlines()]
    return "\n".join(lines) + "\n"


def _study_lines(study: dict, est: list[dict], report: dict) -> list[str]:
    run, jobs = study["run"], study["jobs"]
    t = TARGETS
    ms = workflow_ms(est)
    ref_steps = est[0]["steps"] if est else 0
    lines = []
    cmd = " ".join(
        ["snakemake --profile profiles/default"]
        + ([f"--configfile {report['config']}"] if report.get("config") else [])
        + ["-j2 tables"]
    )
    # per estimates job
    if len(jobs):
        jobs = jobs.assign(model_s=modelled_compute(jobs, ms, ref_steps))
        jobs["overhead_model_s"] = jobs["cpu_time"] - jobs["model_s"]
    stat = lambda col: (float(jobs[col].median()), float(jobs[col].max()))  # noqa: E731
    lines += [
        "## 1. Overhead per estimates job",
        "",
        f"Each of the {len(jobs)} estimates jobs (one per cell's shard) runs every estimator."
        " Its overhead is its CPU minus its estimators' compute: the job's `cpu_time` (its"
        " Snakemake benchmark file) minus the sum of `roadest.compute_cpu_s` (process time"
        " inside the job, in each estimates artifact's metadata) of the estimators it computed"
        " (its log's `to estimate:` line). Cross-check: the same job CPU minus the per-sample"
        " CPU of section 4 x the job's samples x its time steps / the batch's"
        f" {ref_steps} steps (cost taken as proportional to the run's steps).",
        "",
        "| per job | median | max | target |",
        "| --- | --- | --- | --- |",
    ]
    if len(jobs):
        lim = t["overhead_median_s"]
        o, x = stat("overhead_s"), stat("overhead_model_s")
        exact = "overhead_exact_s" in jobs and jobs["cpu_exact"].notna().all()
        rows = [
            ("overhead: `cpu_time` - `compute_cpu_s`", o, f"median <= {lim} s ({_ok(o[0], lim)})"),
            ("overhead: `cpu_time` - section 4's per-sample figures", x, "cross-check"),
        ]
        if exact:
            jobs["overhead_exact_model_s"] = jobs["cpu_exact"] - jobs["model_s"]
            e = stat("overhead_exact_s")
            rows += [
                (
                    "overhead: exact job CPU - `compute_cpu_s`",
                    e,
                    f"median <= {lim} s ({_ok(e[0], lim)})",
                ),
                (
                    "overhead: exact job CPU - section 4's per-sample figures",
                    stat("overhead_exact_model_s"),
                    "cross-check",
                ),
            ]
        rows += [
            ("job CPU, `cpu_time` (benchmark file)", stat("cpu_time"), ""),
            ("estimators' compute, sum of `compute_cpu_s`", stat("compute_s"), ""),
            ("estimators' compute from section 4", stat("model_s"), ""),
        ]
        if exact:
            rows.append(("job CPU, exact (as Snakemake reaped it)", stat("cpu_exact"), ""))
            jobs["missed_s"] = jobs["cpu_exact"] - jobs["cpu_time"]
            rows.append(
                ("what the benchmark file misses (exact - `cpu_time`)", stat("missed_s"), "")
            )
        lines += [f"| {n} | {a:.2f} s | {b:.2f} s | {tg} |" for n, (a, b), tg in rows]
        if exact and float(jobs["missed_s"].median()) > 0.1:
            lines += [
                "",
                f"**The benchmark files miss {float(jobs['missed_s'].median()):.2f} s of a"
                " median estimates job's CPU (up to"
                f" {float(jobs['missed_s'].max()):.2f} s): judge the overhead by the exact"
                " job CPU.**",
            ]
        by_cond = jobs.groupby(jobs["cond"].where(jobs["cond"] != "", "-")).agg(
            jobs=("cpu_time", "size"),
            samples=("rows", "sum"),
            cpu_time=("cpu_time", "median"),
            **({"cpu_exact": ("cpu_exact", "median")} if exact else {}),
            compute_s=("compute_s", "median"),
            overhead_s=("overhead_s", "median"),
            **({"overhead_exact_s": ("overhead_exact_s", "median")} if exact else {}),
            overhead_model_s=("overhead_model_s", "median"),
        )
        lines += [
            "",
            "Medians by condition (s):",
            "",
            _markdown(by_cond),
        ]
    lines += [
        "",
        "Snakemake samples a job's CPU every 0.5 s for its first 15 s and every 30 s after"
        " that, and keeps the last sample: `cpu_time` misses what the job spends after it,"
        " its interpreter's exit included. The exact job CPU has no such gap: it is the rusage"
        " of the job's process (the shell and the script's Python, start to exit) as"
        " Snakemake reaped it (the exit hook wraps `os.waitpid` in `os.wait4` and records it)."
        + (
            f" {study['exact_missing']} jobs had no exit record and count with their `cpu_time`."
            if study.get("exact_missing")
            else ""
        ),
        "",
    ]
    if "parts" in study:
        lines += _parts_lines(study, report.get("imports"))
    # the whole study
    cpu, wall, compute = run["cpu_s"], run["wall_s"], study["compute_s"]
    lines += [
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
        f" <= {t['cpu_ratio']} ({_ok(cpu / compute, t['cpu_ratio'])}) |",
        f"| wall / study CPU (2 cores) | {wall / cpu:.2f} |"
        f" <= {t['wall_cpu_ratio']} ({_ok(wall / cpu, t['wall_cpu_ratio'])}) |",
        *_realism_rows(study, run),
        f"| peak job memory (`max_rss`, benchmark files) | {study['peak_rss_mb']:.0f} MB |"
        f" <= {t['peak_rss_mb']:.0f} MB ({_ok(study['peak_rss_mb'], t['peak_rss_mb'])}) |",
        f"| peak job memory (exact: the peak resident memory, `VmHWM`, of the job's Python) |"
        f" {study['peak_rss_exact_mb']:.0f} MB | <= {t['peak_rss_mb']:.0f} MB"
        f" ({_ok(study['peak_rss_exact_mb'], t['peak_rss_mb'])}) |",
        f"| size of results/ | {study['results_mb']:.0f} MB | |",
        "",
    ]
    lines += [
        f"The machine was busy for {run['machine_cpu_s']:.0f} CPU s during the run"
        f" ({run['machine_cpu_s'] / (max(report['machine']['cores'], 1) * wall):.0%} of its"
        f" {report['machine']['cores']} cores; load average {_fmt_load(run['load_before'])}"
        f" just before): {max(run['machine_cpu_s'] - cpu, 0):.0f} s of it went to other"
        " processes.",
        "",
        "Size of results/data by stage (MB): "
        + ", ".join(f"{k} {v:.0f}" for k, v in study["data_mb"].items())
        + ".",
        "",
        "CPU by stage (sums over the stage's jobs; `cpu_s` from the benchmark files,"
        " `cpu_exact_s` the exact job CPU; `max_s` the longest job, s; `max_rss_mb` the"
        " largest job's peak memory):",
        "",
    ]
    st = study["stages"].copy()
    st["share_of_study"] = st["cpu_s"] / cpu
    lines += [_markdown(st), ""]
    outside = cpu - study["jobs_cpu_s"]
    gap = study["jobs_exact_s"] - study["jobs_cpu_s"]
    own = study["snakemake_own_s"]
    other = study["children_s"] - study["jobs_exact_s"]
    lines += [
        f"CPU outside the jobs' benchmark files: {outside:.0f} s of the study's {cpu:.0f} s"
        f" ({outside / cpu:.0%}; the benchmark files sum to {study['jobs_cpu_s']:.0f} s)."
        + (
            f" Of it: Snakemake's own process {own:.0f} s (start-up, building the DAG,"
            " scheduling, writing each job's script, checking its outputs: the study's CPU"
            " minus that of the children it reaped), what the benchmark files miss of the"
            f" jobs {gap:.0f} s (their exact CPU is {study['jobs_exact_s']:.0f} s: the tail after"
            " Snakemake's last sample, the interpreter's exit, the shell), and"
            f" {other:.0f} s other processes Snakemake started."
            if np.isfinite(own) and np.isfinite(gap) and np.isfinite(other)
            else ""
        ),
        "",
    ]
    # no-op
    noop = study["noop"]
    walls = [r["wall_s"] for r in noop]
    cpus = [r["cpu_s"] for r in noop]
    med = float(np.median(walls)) if walls else np.nan
    lines += [
        "## 3. No-op re-run",
        "",
        "The Makefile's `tables` recipe (flock, stale locks removed, snakemake) run again in"
        " the same copy with nothing changed:"
        + ("" if all(r["nothing_to_do"] for r in noop) else " **it found work to do**")
        + "",
        "",
        "| figure | value | target |",
        "| --- | --- | --- |",
        f"| wall time, median of {len(walls)} | {med:.1f} s |"
        f" <= {t['noop_s']} s ({_ok(med, t['noop_s'])}) |",
        f"| each run | {', '.join(f'{w:.1f}' for w in walls)} s | |",
        f"| CPU of each run | {', '.join(f'{c:.1f}' for c in cpus)} s | |",
        "",
    ]
    return lines


def _parts_lines(study: dict, imports: dict | None) -> list[str]:
    """Where the estimates jobs' CPU goes, from their own logs (:func:`job_parts`), and what
    the jobs' start-up leaves of the study's ratio target."""
    t, jobs, parts = TARGETS, study["jobs"], study["parts"]
    lines = ["### Where an estimates job's CPU goes", ""]
    p = parts.reindex(jobs.index).dropna() if len(jobs) else parts.iloc[:0]
    if not len(p):
        return lines + ["Not in this run's logs (jobs made by an older make_estimates.py).", ""]
    exact = "cpu_exact" in jobs and jobs["cpu_exact"].notna().all()
    cpu = jobs.loc[p.index, "cpu_exact" if exact else "cpu_time"]
    rest = cpu - p.sum(axis=1)
    over = cpu - p["estimating"]
    rows = [
        ("start-up: the interpreter, Snakemake's preamble, the adapter's imports (numpy, pyarrow,"
         " scipy)", p["startup"]),
        ("reading and checking the inputs", p["reading"]),
        ("the true road's band-pass (once per block, shared by the estimators)",
         p["truth_bandpass"]),
        ("scoring every estimator (`metrics.sample_errors`)", p["scoring"]),
        ("writing the outputs", p["writing"]),
        ("the rest (after the log's last line: the interpreter's exit)", rest),
        ("**overhead: job CPU - estimating**", over),
        ("estimating (`compute_cpu_s`, summed)", p["estimating"]),
        ("job CPU" + (" (exact)" if exact else " (`cpu_time`)"), cpu),
    ]  # fmt: skip
    lines += [
        f"Each estimates job logs the CPU of its parts (`time.process_time`; the start-up is"
        f" what the process had used when the adapter began). Medians over the {len(p)} jobs"
        " (so the parts need not add up to the median overhead), s:",
        "",
        "| part | median | max |",
        "| --- | --- | --- |",
        *[f"| {name} | {v.median():.2f} | {v.max():.2f} |" for name, v in rows],
        f"| target for the overhead | {t['overhead_median_s']} | |",
        "",
    ]
    if imports:
        lines += [
            "For scale, fresh processes importing one thing each (median of 3, CPU s, at"
            " another moment of the run): the interpreter alone"
            f" {imports['interpreter']:.2f}, numpy with pyarrow (`from roadest import io`,"
            f" every stage's job) {imports['every job (roadest.io: numpy, pyarrow)']:.2f},"
            f" `import scipy.signal` {imports['scipy.signal']:.2f},"
            f" `import sklearn.decomposition` (pandas and scipy.stats with it)"
            f" {imports['scikit-learn']:.2f}, all that an estimates job imports"
            f" {imports['an estimates job']:.2f}. scikit-learn is imported on `ica`'s first"
            " block, so its import counts in `ica`'s `compute_cpu_s` above, not in the"
            " overhead.",
            "",
        ]
    startup = study["parts"]["startup"]
    if np.isfinite(study.get("snakemake_own_s", np.nan)) and startup.notna().any():
        allowed = (t["cpu_ratio"] - 1.0) * study["compute_s"]
        least = study["snakemake_own_s"] + float(startup.sum())
        lines += [
            f"The study's ratio target ({t['cpu_ratio']}) leaves {allowed:.0f} CPU s for"
            " everything but estimating. Snakemake's own process took"
            f" {study['snakemake_own_s']:.0f} s of this run and its {int(startup.notna().sum())}"
            f" jobs' start-up (their logs' first lines) {float(startup.sum()):.0f} s more:"
            f" {least:.0f} s before any job reads, simulates or scores anything"
            + (" (over what the target leaves)." if least > allowed else "."),
            "",
        ]
    return lines


def _realism_rows(study: dict, run: dict) -> list[str]:
    """The realism study's share of the CPU: rows of the study's table."""
    lim = TARGETS["realism_share"]

    def row(label, r):
        return (
            f"| realism study: {label} | {r['share']:.1%} ({r['realism_s']:.0f} s in"
            f" {r['realism_jobs']} jobs / {r['rest_s']:.0f} s in {r['rest_jobs']}) |"
            f" <= {lim:.0%} ({_ok(r['share'], lim)}) |"
        )

    rows = [
        row(
            "CPU (`cpu_time`) of the jobs with a condition other than paper / the rest",
            study["realism"],
        )
    ]
    if study.get("realism_exact"):
        rows.append(row("the same with the exact job CPU", study["realism_exact"]))
        share = _apportioned_share(study, run)
        rows.append(
            "| realism study: exact, and the CPU outside the jobs shared out by job count |"
            f" {share:.1%} | <= {lim:.0%} ({_ok(share, lim)}) |"
        )
    return rows


def _markdown(frame: pd.DataFrame) -> str:
    """A table in Markdown: integer columns as integers, the others with two decimals."""
    out = frame.copy()
    for col in out.columns:
        if pd.api.types.is_integer_dtype(out[col]):
            out[col] = out[col].astype(str)
    return out.to_markdown(floatfmt=".2f")


def _apportioned_share(study: dict, run: dict) -> float:
    """The realism share with the CPU outside the jobs (exact) shared out by job count."""
    r = study["realism_exact"]
    outside = run["cpu_s"] - r["realism_s"] - r["rest_s"]
    n = r["realism_jobs"] + r["rest_jobs"]
    real = r["realism_s"] + outside * r["realism_jobs"] / n
    rest = r["rest_s"] + outside * r["rest_jobs"] / n
    return real / rest


def _estimator_lines(sim: dict, est: list[dict]) -> list[str]:
    t = TARGETS
    lines = [
        "## 4. Estimators and the quarter-car simulation",
        "",
        f"Cost per sample on a batch of {est[0]['samples'] if est else 0} class C runs of"
        f" {BATCH_LENGTH:.0f} m at {SPEED:.0f} m/s, dt = {DT * 1e3:.0f} ms"
        f" ({est[0]['steps'] if est else 0} steps), {SNR_DB} dB on a1, a2 and deflection, the"
        f" paper's car +-{VARIATION:.0%} on m1, k1, c1; one process with the jobs' environment"
        " (one BLAS thread, the workflow's malloc settings); median of 2 calls after a first"
        " one. The targets are judged on CPU time (equal to wall time on an idle machine with"
        " one thread):",
        "",
        "| estimator | CPU (s) | CPU ms per sample | wall ms per sample | target |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in est:
        goals = []
        if not r["with_fits"] and r["estimator"] in t["ms_per_sample"]:
            lim = t["ms_per_sample"][r["estimator"]]
            goals.append(f"<= {lim:g} ms, issue 16 ({_ok(r['ms_per_sample'], lim)})")
        if not r["with_fits"] and r["estimator"] == "adaptive":
            lim = t["adaptive_issue14_ms"]
            goals.append(f"<= {lim:g} ms, issue 14 ({_ok(r['ms_per_sample'], lim)})")
        lines.append(
            f"| {r['label']} | {r['cpu_s']:.2f} | {r['ms_per_sample']:.1f} |"
            f" {r['wall_ms_per_sample']:.1f} | {'; '.join(goals)} |"
        )
    lines += [
        "",
        f"Quarter-car simulation: {sim['samples']} samples x 100 m at 15 m/s, dt = 1 ms"
        f" ({sim['steps']} steps), m1, k1, c1 varied per sample; median of {sim['repeats']}"
        " runs after a first one (wall time):",
        "",
        "| route | time (s) |",
        "| --- | --- |",
        f"| `vehicle.simulate` (Newmark, vectorised over samples) | {sim['simulate_s']:.2f} |",
        f"| per-sample `scipy.signal.lsim` (timed on {sim['lsim_timed_samples']} samples,"
        f" scaled) | {sim['lsim_s']:.1f} |",
        "",
        f"Speed-up: **{sim['ratio']:.0f}x** (goal: at least {t['simulate_speedup']:.0f}x:"
        f" {'met' if sim['ratio'] >= t['simulate_speedup'] else '**missed**'}). The first call"
        f" of simulate in a process took {sim['simulate_first_s']:.2f} s"
        f" ({sim['ratio_first']:.0f}x): it also pays for the first touch of its output memory.",
        "",
    ]
    return lines


def _scale_lines(scale: dict, report: dict) -> list[str]:
    by_n, by_l = scale["by_n"], scale["by_length"]
    lines = ["## 5. Scale", ""]
    if by_n:
        n0 = min(by_n)
        per = {n: r["run"]["cpu_s"] / r["samples"] for n, r in by_n.items()}
        comp = {n: r["compute_s"] / r["samples"] for n, r in by_n.items()}
        g, gc = growth(per), growth(comp)
        cells = len(scale["conditions"])
        lines += [
            f"The study (`tables`, from clean, -j2) on a reduced cell set: {cells} cells (class"
            f" {SCALE_CELL['road']}, {SCALE_CELL['param']} +-{SCALE_CELL['var_pct']} %,"
            f" {SCALE_CELL['speed_kmh']} km/h, {SCALE_CELL['snr_db']} dB, under the conditions"
            f" {', '.join(scale['conditions'])}), shards of {scale['shard_size']} samples; the"
            " CPU is Snakemake's and its jobs' (`os.wait4`). Linear growth keeps the CPU per"
            " sample constant (ratio 1):",
            "",
            "| samples per cell | estimates jobs | jobs | wall (s) | CPU (s) | CPU ms per sample"
            f" | ratio to {n0} | estimators' ms per sample | ratio to {n0} |"
            " overhead per estimates job, median (s): benchmark file / exact |"
            " peak job memory (MB): `max_rss` / `VmHWM` |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for n, r in sorted(by_n.items()):
            lines.append(
                f"| {n} | {r['estimates_jobs']} | {r['jobs']} | {r['run']['wall_s']:.0f} |"
                f" {r['run']['cpu_s']:.0f} | {1e3 * per[n]:.1f} | {g[n]:.2f} |"
                f" {1e3 * comp[n]:.1f} | {gc[n]:.2f} | {r['overhead_median_s']:.2f} /"
                f" {r['overhead_exact_median_s']:.2f} | {r['peak_rss_mb']:.0f} /"
                f" {r['peak_rss_exact_mb']:.0f} |"
            )
        odd = [n for n in by_n if not is_linear(g[n], 1.0)]
        lines += [
            "",
            (
                "Not linear (CPU per sample more than"
                f" {NONLINEAR:.0%} away from the {n0}-sample case; below 1: fixed costs"
                " shared out over more samples, above 1: faster than linear) at: "
                + ", ".join(f"{n} samples ({g[n]:.2f})" for n in sorted(odd))
                + "."
                if odd
                else f"Linear within {NONLINEAR:.0%} at every size."
                if len(by_n) > 1
                else "One size only: no growth measured."
            ),
            "",
        ]
    if by_l:
        lines += _length_lines(scale)
    return lines


def _length_lines(scale: dict) -> list[str]:
    by_l = scale["by_length"]
    lengths = sorted(by_l)
    l0 = lengths[0]
    exact = all("cpu_exact_s" in r["stages"] for r in by_l.values())
    cpu_col, rss_col = ("cpu_exact_s", "rss_exact_mb") if exact else ("cpu_s", "max_rss_mb")
    source = "the exact job CPU" if exact else "the benchmark files"
    lines = [
        f"One cell (class {SCALE_CELL['road']}, {SCALE_CELL['param']}"
        f" +-{SCALE_CELL['var_pct']} %, {SCALE_CELL['speed_kmh']} km/h, {SCALE_CELL['snr_db']}"
        f" dB, the paper's world), {scale['length_samples']} samples in one shard, at road"
        f" lengths of {', '.join(f'{x:g}' for x in lengths)} m (margins of"
        f" {LENGTH_MARGIN_M:g} m included). CPU per sample (ms) by stage ({source}), and in"
        f" brackets its ratio to the {l0:g} m case; linear growth is the ratio of the lengths"
        f" ({', '.join(f'{x / l0:.3g}' for x in lengths)}):",
        "",
    ]
    stages = sorted(set().union(*(r["stages"].index for r in by_l.values())))
    header = "| stage | " + " | ".join(f"{x:g} m" for x in lengths) + " |"
    lines += [header, "| --- |" + " --- |" * len(lengths)]

    def per_stage(col):
        return {
            st: {x: float(by_l[x]["stages"][col].get(st, np.nan)) for x in lengths} for st in stages
        }

    series = {
        st: {x: v / by_l[x]["samples"] for x, v in vals.items()}
        for st, vals in per_stage(cpu_col).items()
    }
    series["estimators' compute"] = {x: by_l[x]["compute_s"] / by_l[x]["samples"] for x in lengths}
    series["the whole run (os.wait4)"] = {
        x: by_l[x]["run"]["cpu_s"] / by_l[x]["samples"] for x in lengths
    }
    odd = []
    last, prev = lengths[-1], lengths[-2] if len(lengths) > 1 else lengths[-1]
    for st, v in series.items():
        gl = growth(v)
        cells = [f"{1e3 * v[x]:.1f}" + ("" if x == l0 else f" ({gl[x]:.2g}x)") for x in lengths]
        lines.append(f"| {st} | " + " | ".join(cells) + " |")
        step = v[last] / v[prev] if v[prev] else np.nan
        if last != prev and np.isfinite(step) and not is_linear(step, last / prev):
            odd.append(f"{st} ({step:.2g}x for {last / prev:.3g}x)")
    if last != prev:
        lines += [
            "",
            f"Growth between the two longest roads ({prev:g} -> {last:g} m, where the jobs'"
            f" fixed start-up weighs least) more than {NONLINEAR:.0%} away from linear: "
            + ("; ".join(odd) if odd else "none")
            + ".",
        ]
    lines += [
        "",
        "Peak memory by stage (MB, the largest job's; "
        + ("its peak resident set, `VmHWM`" if exact else "`max_rss`")
        + "), and in brackets its ratio to the"
        f" {l0:g} m case:",
        "",
        header,
        "| --- |" + " --- |" * len(lengths),
    ]
    for st, v in per_stage(rss_col).items():
        gl = growth(v)
        cells = [f"{v[x]:.0f}" + ("" if x == l0 else f" ({gl[x]:.2g}x)") for x in lengths]
        lines.append(f"| {st} | " + " | ".join(cells) + " |")
    peak = max(float(r["stages"][rss_col].max()) for r in by_l.values())
    lines += [
        "",
        f"Largest job at any length: {peak:.0f} MB (target <= {TARGETS['peak_rss_mb']:.0f} MB:"
        f" {_ok(peak, TARGETS['peak_rss_mb'])}).",
        "",
    ]
    return lines


PROFILING = """## Profiling one job

Snakemake writes each `script:` job to `.snakemake/scripts/` and deletes it afterwards; keep
it and run it under a profiler (it reads the same inputs and writes the same outputs):

```
snakemake --profile profiles/default -j1 --forcerun estimates --allowed-rules estimates \\
    --skip-script-cleanup -- results/data/errors/road~C/cond~paper/param~mkc/var~60/speed~54/snr~9.5/estimator~ica/shard~0.parquet
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1  # as Snakemake sets them for a 1-thread job
.venv/bin/python -m cProfile -s cumtime .snakemake/scripts/tmp*.make_estimates.py | head -40
/usr/bin/time -f "%e s wall, %U s user, %S s system, %M KB" .venv/bin/python .snakemake/scripts/tmp*.make_estimates.py
```

(`py-spy record -p <pid>` on the running `snakemake` shows the scheduler's own time.) On this
machine the system time of a job is mostly the first touch of fresh memory: compare it with
the user time before optimising arithmetic."""


# ---- main -------------------------------------------------------------------------------


def _job_environment() -> dict[str, str]:
    """The environment of the workflow's jobs (roadest.design.JOB_ENVIRONMENT, one BLAS
    thread as Snakemake gives a 1-thread job), a user's own settings winning."""
    from roadest import design

    env = {**design.JOB_ENVIRONMENT, **dict.fromkeys(THREAD_VARS, "1")}
    return {k: os.environ.get(k, v) for k, v in env.items()}


def _to_json(value):
    if isinstance(value, pd.DataFrame):
        return value.reset_index().to_dict(orient="records")
    if isinstance(value, dict):
        return {str(k): _to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_to_json(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500, help="estimator batch (500)")
    parser.add_argument("--skip-study", action="store_true", help="no study, no no-op re-run")
    parser.add_argument("--skip-scale", action="store_true", help="no scale runs")
    parser.add_argument(
        "--config",
        type=Path,
        help="a config overlay (as snakemake --configfile) for the study and the scale runs,"
        " e.g. tests/config/tiny.yaml",
    )
    parser.add_argument(
        "--work", type=Path, default=WORK, help=f"scratch directory (default {WORK})"
    )
    parser.add_argument(
        "--scale-samples",
        default="500,2000,5000",
        help="samples per cell of the scale runs (500,2000,5000)",
    )
    parser.add_argument("--scale-shard", type=int, default=500, help="their shard size (500)")
    parser.add_argument(
        "--scale-conditions",
        default="paper,damper_1to3",
        help="the reduced cell set: the figure cell under these conditions (paper,damper_1to3)",
    )
    parser.add_argument(
        "--scale-lengths",
        default="100,520,2200",
        help="evaluated road lengths of the length runs, m, 20 m margins on top (100,520,2200)",
    )
    parser.add_argument(
        "--scale-length-samples", type=int, default=100, help="samples of the length runs (100)"
    )
    parser.add_argument("--keep", action="store_true", help="keep the scale runs' directories")
    parser.add_argument(
        "--readme",
        type=Path,
        default=ROOT / "benchmarks" / "README.md",
        help="where the report goes (benchmarks/README.md)",
    )
    args = parser.parse_args(argv)
    if os.environ.get(ENV_MARK) != "1":  # measure in the jobs' environment (set before start)
        job_env = _job_environment()
        original = json.dumps({k: os.environ.get(k) for k in job_env})
        env = {**os.environ, **job_env, ENV_MARK: "1", ENV_ORIGINAL: original}
        sys.stdout.flush()
        os.execve(sys.executable, [sys.executable, str(Path(__file__).resolve()), *argv], env)
    overlays = [args.config.resolve()] if args.config else []
    for o in overlays:
        if not o.is_file():
            parser.error(f"--config {o}: no such file")
    work = args.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    report = {
        "command": " ".join(["python benchmarks/run.py", *argv]),
        "config": str(args.config) if args.config else None,
        "machine": machine(),
    }
    load = report["machine"]["load"][0]
    print(f"load average {load:.2f} at the start", flush=True)
    if load > LOAD_WARNING:
        print(f"warning: the machine is loaded (1-minute load {load:.2f} > {LOAD_WARNING})")
    print("simulate vs lsim ...", flush=True)
    report["simulate"] = bench_simulate(args.samples)
    print(f"  {report['simulate']['ratio']:.0f}x", flush=True)
    print("estimators ...", flush=True)
    report["estimators"] = bench_estimators(args.samples)
    for r in report["estimators"]:
        print(f"  {r['label']}: {r['ms_per_sample']:.1f} CPU ms/sample", flush=True)
    if not args.skip_study:
        print("the study from clean (default config: many minutes) ...", flush=True)
        report["study"] = bench_study(work / "study", overlays)
        run = report["study"]["run"]
        print(f"  wall {run['wall_s']:.0f} s, CPU {run['cpu_s']:.0f} s", flush=True)
    print("imports ...", flush=True)
    report["imports"] = bench_imports()
    if not args.skip_scale:
        print("scale runs ...", flush=True)
        report["scale"] = bench_scale(
            work,
            overlays,
            [int(x) for x in args.scale_samples.split(",") if x],
            args.scale_shard,
            [x for x in args.scale_conditions.split(",") if x],
            [float(x) for x in args.scale_lengths.split(",") if x],
            args.scale_length_samples,
            args.keep,
        )
    text = render(report)
    args.readme.write_text(text)
    (work / "bench.json").write_text(json.dumps(_to_json(report), indent=1, default=str))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
