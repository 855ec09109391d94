"""Fixtures shared by the workflow tests: a fresh copy of the project, and one clean tiny
run (tests/config/tiny.yaml, target ``all``) per test session that several test files
compare against (tests/test_workflow.py, tests/test_reliability.py); and the experiment
scripts as modules, for the tests that pin what they measure."""

import functools
import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
TINY = "tests/config/tiny.yaml"
COPY = ("Snakefile", "workflow", "scripts", "config", "profiles", "tests/config")


@functools.cache
def experiment(name: str):
    """experiments/<name>.py as a module (loaded once; registered in ``sys.modules``, where
    its dataclasses look their module up)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "experiments" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def copy_project(dest: Path) -> Path:
    """The workflow's sources in ``dest`` (no results, no caches)."""
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", ".snakemake")
    for item in COPY:
        src = ROOT / item
        (dest / item).parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dest / item, ignore=ignore)
        else:
            shutil.copy2(src, dest / item)
    return dest


def project_env(wd: Path, **extra: str) -> dict:
    """The environment of a Snakemake run in a copy of the project (:func:`copy_project`):
    the copy's own library first on the path (the workflow stops when the ``roadest`` it
    imports is not the one in its checkout), and no bytecode written into the copy."""
    path = os.pathsep.join(p for p in (str(wd / "scripts"), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "PYTHONPATH": path, **extra}


def study_cells(cfg) -> set:
    """Every (road, param, var_pct, speed_kmh, snr_db, condition) cell of a config: the union
    of the products of each study's lists (``conditions`` ["paper"] when a study lists
    none), computed here independently of the workflow."""
    return {
        (r, p, float(v), float(s), float(n), c)
        for spec in cfg["studies"].values()
        for r in spec["road_classes"]
        for p in spec["parameters"]
        for v in spec["variations_pct"]
        for s in spec["speeds_kmh"]
        for n in spec["snr_db"]
        for c in spec.get("conditions", ["paper"])
    }


def shared_condition(cfg, cond: str, stage: str) -> str:
    """The condition under which a stage of condition ``cond`` is computed, by the rule
    config/README.md states: its own when the condition changes what the stage depends on
    (roads: the road; responses: the road or the car; truth: the road or the recorder's
    rate; noisy and estimates: anything), else the paper's, shared."""
    spec = (cfg.get("conditions") or {}).get(cond, {})
    changes = {
        "roads": "road" in spec,
        "responses": "road" in spec or "car" in spec,
        "truth": "road" in spec or "rate_hz" in spec.get("recorder", {}),
    }[stage]
    return cond if changes else "paper"


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """One uninterrupted tiny run from clean: ``(workdir, CompletedProcess)``."""
    wd = copy_project(tmp_path_factory.mktemp("tiny_clean"))
    proc = subprocess.run(
        [SNAKEMAKE, "--profile", "profiles/default", "--configfile", TINY, "-j2", "all"],
        cwd=wd,
        capture_output=True,
        text=True,
        timeout=900,
        env=project_env(wd),
    )
    if proc.returncode != 0:
        raise AssertionError(
            f"the clean tiny run failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    return wd, proc
