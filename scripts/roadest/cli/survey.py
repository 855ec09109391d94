"""``roadest survey CONFIG``: run the survey workflow (workflow/survey/) on a survey config.

The config is checked here first (:func:`roadest.survey.read`: its schema, every drive read,
each named calibration file, the network), then Snakemake runs the workflow in a child
process with its progress on the terminal. The workflow is found at ``--snakefile``, else
``$ROADEST_SURVEY_WORKFLOW``, else in the checkout the package is installed from (``pip
install -e .``, as the Makefile does): ``workflow/survey/Snakefile`` beside ``scripts/``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from .. import scheduling
from ._common import CLIError

ENV = "ROADEST_SURVEY_WORKFLOW"
"""Environment variable naming the survey workflow's Snakefile."""


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``survey`` command to the subparsers ``sub``."""
    r = sub.add_parser(
        "survey",
        help="a network's drives, per direction of travel, into one table and map",
        description="Run the survey workflow on CONFIG (YAML: drives as paths or globs of logger "
        "exports, the car of each drive, each car's calibration or none, the network or none; "
        "docs/survey.md). Writes, under the config's output folder, per drive its profile, "
        "segments and matches (Parquet) and the network table per section and direction as "
        "sections.csv, .geojson, .gpkg, .html (map) and .png. Reruns only what changed.",
    )
    r.add_argument("config", metavar="CONFIG", help="the survey config (YAML)")
    r.add_argument("-j", "--jobs", type=int, default=2, help="jobs at once (default 2)")
    r.add_argument("-n", "--dry-run", action="store_true", help="list the jobs, run none")
    r.add_argument(
        "--snakefile", help=f"the workflow's Snakefile (default: ${ENV}, the checkout's)"
    )
    r.add_argument("--profile", help="a Snakemake profile, e.g. profiles/slurm for a SLURM cluster")
    r.set_defaults(func=run)
    return r


def snakefile(given: str | None = None) -> Path:
    """The survey workflow's Snakefile (see the module docstring); ``CLIError`` if none."""
    if given or os.environ.get(ENV):
        p = Path(given or os.environ[ENV])
        if not p.is_file():
            raise CLIError(f"survey workflow {p} does not exist")
        return p
    p = Path(__file__).resolve().parents[3] / "workflow" / "survey" / "Snakefile"
    if not p.is_file():
        raise CLIError(
            f"the survey workflow is not beside this installation ({p}): give --snakefile "
            f"or set {ENV} to a copy of the repository's workflow/survey/Snakefile"
        )
    return p


def command(
    config: str, snake: Path, jobs: int, dry_run: bool, profile: str | None = None
) -> list[str]:
    """The Snakemake command line that runs the survey."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(snake), "-j", str(jobs),
           "--config", f"survey={Path(config).resolve()}", "--rerun-incomplete"]  # fmt: skip
    if profile:
        cmd += ["--profile", profile]
    else:  # the local run's rate limit (roadest.scheduling)
        cmd += ["--max-jobs-per-timespan", scheduling.RATE_LIMIT]
    if dry_run:
        cmd.append("-n")
    return cmd


def run(args) -> int:
    """Run ``roadest survey`` on parsed arguments; returns the exit status."""
    from .. import survey

    if args.jobs < 1:
        raise CLIError(f"--jobs must be at least 1, got {args.jobs}")
    snake = snakefile(args.snakefile)
    try:
        sv = survey.read(args.config)
    except survey.SurveyError as exc:
        raise CLIError(str(exc).replace("\n", " ")) from None
    print(
        f"survey {args.config}: {len(sv.drives)} drive(s) by "
        f"{len({d.car for d in sv.drives})} car(s), network "
        f"{sv.network or 'built from the tracks'}; output {Path(sv.output).resolve()}",
        flush=True,
    )
    done = subprocess.run(command(args.config, snake, args.jobs, args.dry_run, args.profile))
    if done.returncode == 0 and not args.dry_run:
        print(f"wrote {Path(sv.output).resolve() / 'sections'}.csv, .geojson, .gpkg, .html, .png")
    return done.returncode
