"""The package as a stranger installs it: its declared dependencies against what it imports,
and (slow) the wheel built from this checkout, installed into a fresh venv outside it, run
from a temporary folder."""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ROOT / "scripts" / "roadest"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _imported_top_levels() -> set[str]:
    """Top-level names every module of the library imports (absolute imports only)."""
    names = set()
    for path in LIBRARY.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def test_dependencies_list_what_the_library_imports():
    """Every third-party module the library imports is provided by a distribution that
    pyproject.toml declares, and every declared distribution is imported (none extra)."""
    declared = {
        canonicalize_name(Requirement(r).name) for r in PYPROJECT["project"]["dependencies"]
    }
    third_party = _imported_top_levels() - set(sys.stdlib_module_names) - {"roadest"}
    provider = packages_distributions()
    needed = {}
    for module in sorted(third_party):
        dists = provider.get(module)
        assert dists, (
            f"{module!r} is imported by the library but no installed distribution provides it"
        )
        needed[module] = {canonicalize_name(d) for d in dists}
    missing = {m: d for m, d in needed.items() if not d & declared}
    assert not missing, f"imported but not in pyproject.toml's dependencies: {missing}"
    unused = declared - set().union(*needed.values())
    assert not unused, f"declared but never imported by scripts/roadest: {sorted(unused)}"


def test_package_data_holds_what_the_installed_package_reads():
    """The config's schema and the default config are package data (one copy each: the
    default config is a link to the study's config/config.yaml)."""
    from roadest import config

    assert config.SCHEMA.parent == config.DEFAULT.parent == LIBRARY / "data"
    assert config.DEFAULT.resolve() == (ROOT / "config" / "config.yaml").resolve()
    assert not (ROOT / "workflow" / "schemas" / "config.schema.yaml").exists()
    data = PYPROJECT["tool"]["setuptools"]["package-data"]["roadest"]
    assert "data/*.yaml" in data


def test_config_load_takes_a_path_or_finds_the_packaged_one(tmp_path, monkeypatch):
    """``roadest.config.load`` takes one overlay path (or several) over the packaged default,
    from any folder."""
    from roadest import config

    tiny = ROOT / "tests" / "config" / "tiny.yaml"
    monkeypatch.chdir(tmp_path)
    assert config.load().n_samples == config.read_yaml(ROOT / "config" / "config.yaml")["n_samples"]
    one, listed = config.load(tiny), config.load([str(tiny)])
    assert one.to_dict() == listed.to_dict()
    assert one.n_samples == config.read_yaml(tiny)["n_samples"] != config.load().n_samples


def test_version_answers(capsys):
    """``roadest --version`` prints the installed distribution's version."""
    from importlib.metadata import version

    from roadest import cli

    with pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"roadest {version('roadest')}"


def _site_packages(python: Path) -> Path:
    out = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return Path(out.stdout.strip())


@pytest.mark.slow
def test_the_wheel_installs_and_runs_outside_the_checkout(tmp_path):
    """The wheel (``pip wheel --no-deps`` of a copy of the package's sources) installed into a
    fresh venv outside the checkout, its dependencies taken from this test's venv through a
    .pth line (so the editable finder of roadest, run by a .pth of this venv's own, is not
    loaded): ``roadest`` imports from the new venv, ``roadest --version`` answers,
    ``roadest.config.load()`` finds the packaged config, and ``roadest estimate`` reads a
    phone's export from a temporary folder."""
    src = tmp_path / "src"
    (src / "scripts").mkdir(parents=True)
    shutil.copy2(ROOT / "pyproject.toml", src / "pyproject.toml")
    shutil.copytree(ROOT / "config", src / "config")
    shutil.copytree(
        LIBRARY, src / "scripts" / "roadest", symlinks=True,
        ignore=shutil.ignore_patterns("__pycache__"),
    )  # fmt: skip
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(src)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    (wheel,) = wheels.glob("roadest-*.whl")

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    new_site = _site_packages(python)
    ours = Path(sysconfig.get_paths()["purelib"])
    (new_site / "test_deps.pth").write_text(f"{ours}\n")  # a path line: its .pth files never run
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
         "--no-index", "-q", str(wheel)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip

    work = tmp_path / "elsewhere"
    work.mkdir()
    shutil.copy2(ROOT / "tests" / "data" / "phyphox-gyor" / "q1_00.zip", work)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}

    def run(*args):
        return subprocess.run(
            list(args), cwd=work, env=env, capture_output=True, text=True, timeout=600
        )

    probe = run(
        str(python),
        "-c",
        "import json, sys, roadest, roadest.config as c; cfg = c.load();"
        " print(json.dumps({'file': roadest.__file__, 'version': roadest.__version__,"
        " 'config': str(c.DEFAULT), 'n_samples': cfg.n_samples, 'path': sys.path}))",
    )
    assert probe.returncode == 0, probe.stderr
    got = json.loads(probe.stdout)
    assert Path(got["file"]).is_relative_to(new_site), got["file"]
    assert Path(got["config"]).is_relative_to(new_site) and not Path(got["config"]).is_symlink()
    assert got["n_samples"] > 0
    on_path = {Path(p).resolve() for p in got["path"] if p} - {ours.resolve()}
    assert not [p for p in on_path if p.is_relative_to(ROOT)], got["path"]  # not scripts/

    version = run(str(venv / "bin" / "roadest"), "--version")
    assert version.returncode == 0, version.stderr
    assert version.stdout.strip() == f"roadest {got['version']}" and got["version"] != "unknown"

    est = run(str(venv / "bin" / "roadest"), "estimate", "q1_00.zip", "--json")
    assert est.returncode == 0, est.stderr
    report = json.loads(est.stdout)
    assert report["estimator"] == "wiener"  # a phone's a1 alone
    assert report["iso_class"] in "ABCDEFGH" and 0.5 < report["iri_m_per_km"] < 20
    assert report["segments"] and report["recording"]["rate_hz"] > 90
