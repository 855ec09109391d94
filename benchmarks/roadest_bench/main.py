"""``make bench``'s entry: parse the options, re-execute in the jobs' environment, run each
part, write benchmarks/README.md and the figures as JSON (``<work>/bench.json``)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from . import cli_timings, imports, machine, micro, readme, scale, study
from .runner import job_environment
from .settings import ENTRY, ENV_MARK, ENV_ORIGINAL, LOAD_WARNING, ROOT, WORK


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x]


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x]


def parser() -> argparse.ArgumentParser:
    """The options of ``python benchmarks/run.py``."""
    p = argparse.ArgumentParser(
        description="roadest benchmarks: measure, then rewrite benchmarks/README.md."
    )
    add = p.add_argument
    add("--samples", type=int, default=500, help="estimator batch (500)")
    add("--skip-study", action="store_true", help="no study, no no-op re-run")
    add("--skip-scale", action="store_true", help="no scale runs")
    add("--skip-cli", action="store_true", help="no timings of the roadest command")
    add("--config", type=Path, help="a config overlay (as snakemake --configfile) for the study"
        " and the scale runs, e.g. tests/config/tiny.yaml")  # fmt: skip
    add("--work", type=Path, default=WORK, help=f"scratch directory (default {WORK})")
    add("--scale-samples", type=_ints, default=[500, 2000, 5000],
        help="samples per cell of the scale runs (500,2000,5000)")  # fmt: skip
    add("--scale-shard", type=int, default=500, help="their shard size (500)")
    add("--scale-conditions", type=lambda s: [x for x in s.split(",") if x],
        default=["paper", "damper_1to3"],
        help="the reduced cell set: the figure cell under these conditions (paper,damper_1to3)")  # fmt: skip
    add("--scale-lengths", type=_floats, default=[100.0, 520.0, 2200.0],
        help="evaluated road lengths of the length runs, m, 20 m margins on top (100,520,2200)")  # fmt: skip
    add("--scale-length-samples", type=int, default=100, help="samples of the length runs (100)")
    add("--keep", action="store_true", help="keep the scale runs' directories")
    add("--readme", type=Path, default=ROOT / "benchmarks" / "README.md",
        help="where the report goes (benchmarks/README.md)")  # fmt: skip
    return p


def reexec_in_job_environment(argv: list[str]) -> None:
    """Re-execute this script with the jobs' environment (one BLAS thread, the workflow's
    malloc settings) unless it already runs with it; the user's values are kept aside for
    Snakemake (:func:`~roadest_bench.runner.user_environment`)."""
    if os.environ.get(ENV_MARK) == "1":
        return
    job_env = job_environment()
    original = json.dumps({k: os.environ.get(k) for k in job_env})
    env = {**os.environ, **job_env, ENV_MARK: "1", ENV_ORIGINAL: original}
    sys.stdout.flush()
    os.execve(sys.executable, [sys.executable, str(ENTRY), *argv], env)


def to_json(value):
    """A report as plain JSON values (data frames as lists of records)."""
    if isinstance(value, pd.DataFrame):
        return value.reset_index().to_dict(orient="records")
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _say(text: str) -> None:
    print(text, flush=True)


def collect(args, argv: list[str], overlays: list[Path], work: Path) -> dict:
    """Run every part not skipped; the report :func:`~roadest_bench.readme.render` reads."""
    report = {"command": " ".join(["python benchmarks/run.py", *argv]),
              "config": str(args.config) if args.config else None, "machine": machine.machine()}  # fmt: skip
    load = report["machine"]["load"][0]
    _say(f"load average {load:.2f} at the start")
    if load > LOAD_WARNING:
        _say(f"warning: the machine is loaded (1-minute load {load:.2f} > {LOAD_WARNING})")
    _say("simulate vs lsim ...")
    report["simulate"] = micro.bench_simulate(args.samples)
    _say("estimators ...")
    report["estimators"] = micro.bench_estimators(args.samples)
    for r in report["estimators"]:
        _say(f"  {r['label']}: {r['ms_per_sample']:.1f} CPU ms/sample")
    if not args.skip_study:
        _say("the study from clean (default config: many minutes) ...")
        report["study"] = study.bench_study(work / "study", overlays)
    _say("imports ...")
    report["imports"] = imports.bench_imports()
    if not args.skip_scale:
        _say("scale runs ...")
        report["scale"] = scale.bench_scale(
            work, overlays, args.scale_samples, args.scale_shard, args.scale_conditions,
            args.scale_lengths, args.scale_length_samples, args.keep,
        )  # fmt: skip
    if not args.skip_cli:
        _say("the roadest command ...")
        report["cli"] = cli_timings.bench_cli(work / "cli")
    return report


def main(argv=None) -> int:
    """``python benchmarks/run.py [options]``: measure, write the README; 0 on success."""
    argv = sys.argv[1:] if argv is None else list(argv)
    p = parser()
    args = p.parse_args(argv)
    reexec_in_job_environment(argv)
    overlays = [args.config.resolve()] if args.config else []
    for o in overlays:
        if not o.is_file():
            p.error(f"--config {o}: no such file")
    work = args.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    report = collect(args, argv, overlays, work)
    text = readme.render(report)
    args.readme.write_text(text)
    (work / "bench.json").write_text(json.dumps(to_json(report), indent=1, default=str))
    print(text)
    return 0
