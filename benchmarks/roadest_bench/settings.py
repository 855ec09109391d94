"""What the benchmarks measure on and against: the project's paths, the estimator batch, the
reduced cell set of the scale runs, and the targets the README judges each figure by."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
"""The project's working tree (the benchmarks measure it as it is)."""
WORK = ROOT / "benchmarks" / "work"
ENTRY = ROOT / "benchmarks" / "run.py"
"""The script ``make bench`` runs (re-executed in the jobs' environment)."""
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
HOOK = Path(__file__).resolve().parent / "hook" / "sitecustomize.py"
"""The exit hook every Python process of a measured run imports (on its PYTHONPATH)."""

SPEED = 15.0  # m/s, the benchmark batch's speed (54 km/h)
DT = 1e-3  # s
DX = 0.05  # m
BATCH_LENGTH = 140.0  # m: 100 m evaluated and 20 m margins, as the study's runs
SNR_DB = 9.5
VARIATION = 0.6  # +-60 % uniform on m1, k1, c1

ENV_MARK = "ROADEST_BENCH_JOB_ENV"
ENV_ORIGINAL = "ROADEST_BENCH_ORIGINAL_ENV"
PROCLOG_VAR = "ROADEST_BENCH_PROCLOG"
"""The variable naming the exit hook's output file (hook/sitecustomize.py reads it)."""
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
    "adaptive_ceiling_ms_per_sample": 10.0,
}
"""What each figure is judged by: an estimates job's overhead (median, CPU s), the study's CPU
over its estimators' compute, its wall time over its CPU on 2 cores, the realism study's share
of the rest's CPU, the largest job's peak memory (MB), the no-op re-run's wall time (s),
``vehicle.simulate``'s speed-up over per-sample ``lsim``, the speed goal of the costly
estimators (CPU ms per sample) and the ceiling on ``adaptive``'s cost per sample (the most it
may cost to stay in the study, CPU ms)."""
