"""Fixtures shared by the workflow tests: a fresh copy of the project, and one clean tiny
run (tests/config/tiny.yaml, target ``all``) per test session that several test files
compare against (tests/test_workflow.py, tests/test_reliability.py, tests/test_artifacts.py);
and the experiment scripts as modules, for the tests that pin what they measure.

Under pytest-xdist (``make test`` runs two workers) :func:`once_per_session` makes the first
worker that asks build a shared result while the others wait on a file lock, then read it."""

import functools
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from filelock import FileLock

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


def smk(workdir, *args, check: bool = False, timeout: float = 900) -> subprocess.CompletedProcess:
    """``snakemake *args`` in a copy of the project (its own library first, :func:`project_env`),
    output captured; with ``check``, an AssertionError carrying the output's tail on failure."""
    proc = subprocess.run(
        [SNAKEMAKE, *args],
        cwd=workdir,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=project_env(Path(workdir)),
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"snakemake {' '.join(args)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    return proc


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


def once_per_session(tmp_path_factory, name: str, build: Callable[[Path], dict]) -> tuple:
    """``build(folder)`` run once per test session, across pytest-xdist workers.

    The first worker to ask builds in ``<session base>/<name>`` under a file lock and writes
    the JSON of the result beside it; the others wait for the lock and read it (the xdist
    documentation's pattern). Without xdist it builds in a fresh temporary folder. An
    exception in ``build`` is written too and raised again in every worker that asks.

    Returns ``(folder, result)``."""
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        folder = tmp_path_factory.mktemp(name)
        return folder, build(folder)
    root = tmp_path_factory.getbasetemp().parent  # one per session, shared by its workers
    folder, done = root / name, root / f"{name}.json"
    with FileLock(str(root / f"{name}.lock")):
        if not done.is_file():
            folder.mkdir()
            try:
                out = {"result": build(folder)}
            except Exception as exc:  # noqa: BLE001 (reported in every worker below)
                out = {"error": f"{type(exc).__name__}: {exc}"}
            done.write_text(json.dumps(out))
    out = json.loads(done.read_text())
    if "error" in out:
        raise AssertionError(f"{name}, built once for the session, failed: {out['error']}")
    return folder, out["result"]


def _run_tiny(wd: Path) -> dict:
    copy_project(wd)
    args = ["--profile", "profiles/default", "--configfile", TINY, "-j2", "all"]
    proc = smk(wd, *args)
    return {
        "args": [SNAKEMAKE, *args],
        "returncode": proc.returncode,
        "stdout": proc.stdout,
        "stderr": proc.stderr,
    }


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """One uninterrupted tiny run from clean: ``(workdir, CompletedProcess)``, run once per
    test session (whichever worker asks first). Read it, never write in it: a test that
    changes a run works on a copy (:func:`copy_run`)."""
    wd, out = once_per_session(tmp_path_factory, "tiny_clean", _run_tiny)
    proc = subprocess.CompletedProcess(**out)
    if proc.returncode != 0:
        raise AssertionError(
            f"the clean tiny run failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    return wd, proc


def copy_run(src: Path, dest: Path) -> Path:
    """A copy of a finished run's folder (sources, results and Snakemake's records, times
    kept) that a test may change."""
    shutil.copytree(src, dest, symlinks=True)
    return dest


def pytest_collection_modifyitems(config, items):
    """Keep the tests that share a module- or session-scoped fixture of a test module on one
    pytest-xdist worker (``--dist loadgroup``), so the fixture is built once: tests joined by
    any such fixture, directly or through another test, form one ``xdist_group``. The
    fixtures of conftest.py are built once across the workers by :func:`once_per_session`."""
    parent: dict = {}

    def root(key):
        while parent[key] != key:
            parent[key] = parent[parent[key]]
            key = parent[key]
        return key

    shared_keys = {}
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        keys = []
        for name in info.names_closure if info else ():
            for fixturedef in info.name2fixturedefs.get(name, ())[-1:]:
                if fixturedef.scope in ("module", "session") and fixturedef.baseid.endswith(".py"):
                    keys.append((fixturedef.baseid, name))
        for key in keys:
            parent.setdefault(key, key)
            parent[root(key)] = root(keys[0])
        shared_keys[item] = keys
    for item, keys in shared_keys.items():
        if keys:
            baseid, name = root(keys[0])
            item.add_marker(pytest.mark.xdist_group(f"{Path(baseid).stem}.{name}"))
