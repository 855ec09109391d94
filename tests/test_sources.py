"""An edit re-runs what it changes, and nothing else: on a copy of a finished tiny run, a
content edit of one module plans (dry-run) exactly the stages and cells that run it
(docs/design.md, "What an edit re-runs")."""

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from conftest import SNAKEMAKE, TINY, project_env

pytestmark = pytest.mark.slow

LIB = "scripts/roadest"
STUDY = {"roads", "responses", "truth", "noisy", "estimates", "estimates_extra"}
"""The rules that simulate or estimate (the study's jobs)."""
AFTER = {"errors_table", "tables", "figures", "all"}
"""The rules downstream of every score (they gather, or draw, every cell)."""
REPORT = {"tables", "figures", "all"}


def dry_run(wd: Path) -> list[tuple[str, dict]]:
    """The jobs a dry-run of target ``all`` plans: (rule, wildcards) each."""
    proc = subprocess.run(
        [SNAKEMAKE, "all", "-n", "--configfile", TINY],
        cwd=wd, capture_output=True, text=True, timeout=600, env=project_env(wd),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    jobs = []
    for block in re.split(r"^(?:local)?rule ", proc.stdout, flags=re.M)[1:]:
        rule = block.split(":", 1)[0].strip()
        m = re.search(r"^\s+wildcards: (.*)$", block, re.M)
        wildcards = dict(kv.split("=", 1) for kv in m.group(1).split(", ")) if m else {}
        jobs.append((rule, wildcards))
    return jobs


def after_edit(wd: Path, *rels: str) -> list[tuple[str, dict]]:
    """The jobs planned after a content edit of each file of ``rels`` (restored afterwards)."""
    saved = {rel: ((wd / rel).read_text(), (wd / rel).stat()) for rel in rels}
    try:
        for rel, (text, _) in saved.items():
            (wd / rel).write_text(
                text + ("\n.. edited\n" if rel.endswith(".rst") else "\n# edited\n")
            )
        return dry_run(wd)
    finally:
        for rel, (text, st) in saved.items():
            (wd / rel).write_text(text)
            os.utime(wd / rel, (st.st_atime, st.st_mtime))


@pytest.fixture(scope="module")
def run(tiny_run, tmp_path_factory):
    """A private copy of the finished tiny run (its results and Snakemake's records)."""
    src, _ = tiny_run
    wd = tmp_path_factory.mktemp("sources") / "run"
    shutil.copytree(src, wd, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
    assert dry_run(wd) == []
    return wd


def rules(jobs) -> set[str]:
    return {r for r, _ in jobs}


def half_car_conditions() -> set[str]:
    cfg = yaml.safe_load(Path(__file__).parent.joinpath("config/tiny.yaml").read_text())
    conds = cfg.get("conditions") or {}
    return {c for c, spec in conds.items() if spec.get("car", {}).get("model") == "halfcar"}


NOTHING = [
    f"{LIB}/config.py",  # the settings passed as params carry the values
    f"{LIB}/cli/__init__.py",
    f"{LIB}/cli/estimate.py",
    f"{LIB}/logger_files/_table.py",
    f"{LIB}/sections.py",
    f"{LIB}/drive.py",
    f"{LIB}/recording.py",
    f"{LIB}/stretches.py",
    f"{LIB}/segments.py",
    f"{LIB}/survey/__init__.py",
    f"{LIB}/scheduling.py",  # the workflow's hooks, no stage runs it
    f"{LIB}/study/sources.py",  # the workflow's own: no stage runs it
    "workflow/report/table3.rst",
    "workflow/report/fig4_observed.rst",
]


def test_an_edit_outside_the_study_plans_nothing(run):
    """Every file of :data:`NOTHING` edited at once, one dry run: an edit re-runs the jobs
    that declare the file, so what the edits plan together is the union of what each plans
    alone, and an empty union is an empty plan for each (edit them one by one to find the
    file a failure names no more precisely)."""
    assert after_edit(run, *NOTHING) == []


@pytest.mark.parametrize("rel", [f"{LIB}/report/captions.py", f"{LIB}/report/tables.py"])
def test_the_report_reruns_the_tables_and_figures_only(run, rel):
    planned = rules(after_edit(run, rel))
    assert "tables" in planned and planned <= REPORT


def test_metrics_reruns_the_scoring_only(run):
    """Every cell's estimates jobs, which score the stored estimates again and estimate
    nothing (the estimators' code digests leave the scoring out: tests/test_workflow.py runs
    it), then the tables and figures; no simulation."""
    jobs = after_edit(run, f"{LIB}/metrics.py")
    assert rules(jobs) == {"estimates", "estimates_extra"} | AFTER


def test_halfcar_reruns_the_half_car_cells_from_their_responses_on(run):
    """And the estimator that fits a half-car itself (calibrated), wherever it runs."""
    jobs = after_edit(run, f"{LIB}/halfcar.py")
    half = half_car_conditions()
    assert half and not rules(jobs) & {"roads", "truth"}
    assert {w["cond"] for r, w in jobs if r == "responses"} == half
    for r, w in jobs:
        if r in {"responses", "noisy", "estimates"}:
            assert w["cond"] in half, (r, w)
        if r == "estimates_extra":
            assert w["estimator"] == "calibrated", (r, w)


def test_an_estimator_reruns_its_estimates_only(run):
    """One estimator's module: the estimates jobs (one per cell's shard; the job recomputes
    and re-scores that estimator only, tests/test_workflow.py) and the tables after them."""
    jobs = after_edit(run, f"{LIB}/estimators/adaptive.py")
    assert rules(jobs) == {"estimates"} | AFTER


def test_an_edit_of_the_band_confinement_reruns_only_what_calibrates_from_it(run):
    """The calibration runs the band and grid functions of :mod:`roadest.confinement`: its
    estimator's jobs re-run, no simulation and no other estimator."""
    jobs = after_edit(run, f"{LIB}/confinement.py")
    assert rules(jobs) == {"estimates_extra"} | AFTER
    assert {w["estimator"] for r, w in jobs if r == "estimates_extra"} == {"calibrated"}
