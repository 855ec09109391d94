"""Estimators from other packages (the entry-point group ``roadest.estimators``).

The example of docs/adding-an-estimator.md is installed here as a real distribution on a
temporary path (a ``.dist-info`` folder with ``METADATA`` and ``entry_points.txt``, found
by :mod:`importlib.metadata`), and

- registers with the same contract as the built-in estimators (and is accurate: it is a
  real method, checked on a clean simulated run of the nominal car);
- runs through the tiny study, whose tables and errors table then hold its rows;
- a plug-in that fails to import leaves roadest working, and a config that names its
  estimator stops with one line naming the entry point, its distribution and the error.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from conftest import ROOT, SNAKEMAKE, TINY, copy_run

DIST = "example-roadest-estimators"


def docs_example() -> str:
    """The Python code block of docs/adding-an-estimator.md (the complete example)."""
    text = (ROOT / "docs/adding-an-estimator.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    return next(b for b in blocks if b.startswith('"""wheel_balance'))


def install(site: Path, name: str, entry_points: dict[str, str], modules: dict[str, str]) -> Path:
    """A distribution ``name`` 0.1.0 on the path ``site``: its modules and a dist-info."""
    site.mkdir(parents=True, exist_ok=True)
    for mod, code in modules.items():
        (site / f"{mod}.py").write_text(code)
    info = site / f"{name.replace('-', '_')}-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1.0\n")
    lines = "".join(f"{k} = {v}\n" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[roadest.estimators]\n{lines}")
    return site


PROBE = '''"""Probe estimators: record what the estimates job hands them (one JSON file per call
in $ROADEST_PROBE_DIR) and return a flat road."""
import json, os, uuid
import numpy as np
from roadest.estimators import register

FIELDS = ("m1", "m2", "k1", "k2", "c1", "c2", "damper_ratio")


def _record(name, observed, dt, speed, car, truth):
    rec = {"name": name, "sensors": sorted(observed), "rows": len(observed["a1"]),
           "dt": dt, "speed": speed, "car": {k: float(getattr(car, k)) for k in FIELDS},
           "truth_is_none": truth is None,
           "truth_sums": None if truth is None else np.sum(truth, axis=-1).tolist()}
    path = os.path.join(os.environ["ROADEST_PROBE_DIR"], f"{uuid.uuid4().hex}.json")
    with open(path, "w") as f:
        json.dump(rec, f)
    n = len(observed["a1"])
    return np.zeros_like(observed["a1"]), {"flag": np.zeros(n, bool)}


@register("probe", sensors=("a1",), optional=("a2", "deflection"))
def probe(observed, dt, speed, car, truth=None):
    return _record("probe", observed, dt, speed, car, truth)


@register("probe_oracle", sensors=("a1",), oracle=True)
def probe_oracle(observed, dt, speed, car, truth=None):
    return _record("probe_oracle", observed, dt, speed, car, truth)
'''
"""A test-only plug-in that records what the workflow's estimates job gives an estimator."""


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return install(
        tmp_path_factory.mktemp("site"),
        DIST,
        {"wheel_balance": "example_wheel_balance", "probe": "example_probe"},
        {"example_wheel_balance": docs_example(), "example_probe": PROBE},
    )


def python(code: str, site: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)


@pytest.mark.heavy
def test_the_plugin_registers_with_the_contract(site):
    code = """
import json
import numpy as np
from roadest import estimators, iso8608, metrics, vehicle
e = estimators.get("wheel_balance")
rng = np.random.default_rng(1)
dt, v = 1e-3, 15.0
x = iso8608.taper(iso8608.profile("C", 140, 0.05, rng, n_profiles=3), 0.05, 5)
road = vehicle.road_to_time(x, 0.05, v, dt)
obs = vehicle.simulate(vehicle.PAPER_CAR, road, dt).sensors()
est, info = estimators.estimate_with_info("wheel_balance", obs, dt, v, vehicle.PAPER_CAR)
err = metrics.relative_error(road, est, dt, v)
print(json.dumps({"plugin": e.plugin, "sensors": e.sensors, "oracle": e.oracle,
                  "module": e.module, "names": estimators.NAMES, "err": err.tolist(),
                  "flag": info["flag"].tolist(), "errors": estimators.PLUGIN_ERRORS}))
"""
    proc = python(code, site)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["plugin"] == f"{DIST}==0.1.0" and out["errors"] == {}
    assert out["sensors"] == ["a1", "a2", "deflection"] and out["oracle"] is False
    assert out["module"] == "example_wheel_balance" and "wheel_balance" in out["names"]
    assert out["flag"] == [False, False, False]
    # a real method: the wheel's force balance on clean data of the nominal car (measured
    # 0.3-0.5 %; the double integration's 0.5 Hz cut is below the band's 0.75 Hz)
    assert max(out["err"]) < 2.0, out["err"]


@pytest.mark.heavy
def test_a_broken_plugin_is_reported_not_fatal(tmp_path):
    site = install(
        tmp_path / "site",
        "broken-estimators",
        {"broken": "broken_estimator"},
        {"broken_estimator": "import not_a_module_anywhere\n"},
    )
    code = """
import json, yaml
from roadest import config, estimators
raw = yaml.safe_load(open("%s"))
raw["estimators"] = ["wiener", "broken"]
try:
    config.validate(raw)
    msg = None
except config.ConfigError as exc:
    msg = str(exc)
print(json.dumps({"errors": estimators.PLUGIN_ERRORS, "msg": msg, "wiener": "wiener" in estimators.NAMES}))
""" % (ROOT / TINY)
    proc = python(code, site)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["wiener"]  # roadest's own estimators still work
    why = out["errors"]["broken"]
    assert "broken = broken_estimator of broken-estimators==0.1.0" in why
    assert "ModuleNotFoundError" in why and "not_a_module_anywhere" in why
    assert out["msg"].startswith("estimators[1] = 'broken': unknown") and why in out["msg"]
    assert "\n" not in out["msg"]


@pytest.mark.slow
def test_the_plugin_runs_through_the_tiny_study(site, tiny_run, tmp_path):
    """On a copy of the finished tiny run: the simulation stages and wiener's estimates are
    up to date (their settings do not depend on the other estimators), so the run computes
    the plug-in's estimators, the scores and the tables."""
    wd = copy_run(tiny_run[0], tmp_path / "wd")
    cfg = yaml.safe_load((ROOT / TINY).read_text())
    cfg["estimators"] = ["wiener", "wheel_balance", "probe", "probe_oracle"]
    # the plug-in needs a2 and the deflection, which a half-car condition does not record
    realism = cfg["studies"]["realism"]
    realism["conditions"] = [c for c in realism["conditions"] if not c.startswith("phone_")]
    realism["extra_estimators"] = {"calibrated": ["paper"]}
    (wd / "plugin.yaml").write_text(yaml.safe_dump(cfg))
    probe_dir = tmp_path / "probe"
    probe_dir.mkdir()
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(wd / "scripts"), str(site)]),
        "PYTHONDONTWRITEBYTECODE": "1",
        "ROADEST_PROBE_DIR": str(probe_dir),
    }
    args = [SNAKEMAKE, "--profile", "profiles/default", "--configfile", "plugin.yaml", "-j2"]
    proc = subprocess.run(
        [*args, "tables"], cwd=wd, capture_output=True, text=True, env=env, timeout=900
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    errors = pd.read_parquet(wd / "results/tables/errors.parquet")
    rows = errors[errors.estimator == "wheel_balance"]
    assert len(rows) == (errors.estimator != "calibrated").sum() / 4 and not rows.flag.any()
    check_the_seam(wd, cfg, probe_dir)
    # the force balance needs no suspension model: a k1 or c1 60 % off leaves it near its
    # clean error (measured 2.6-3.3 % on these 30 m runs), while wiener's grows (20 % for k1);
    # m1 enters it (m1 a1 / k2), so the m and mkc cells are worse
    suspension = rows[rows.param.isin(["k", "c"])]
    assert suspension.relative_error.max() < 5.0
    k60 = errors[(errors.param == "k") & (errors.var_pct == 60)]
    by = k60.groupby("estimator").relative_error.mean()
    assert by["wheel_balance"] < by["wiener"] / 3
    for n in (3, 7, 8):
        table = (wd / f"results/tables/table{n}.md").read_text()
        assert "wheel_balance" in table

    # the plug-in's file is an input of its jobs, and its version is in their settings: an
    # edit of the module, or an upgrade of the distribution, re-plans its jobs only
    def plan():
        proc = subprocess.run(
            [*args, "tables", "-n", "--quiet", "rules"],
            cwd=wd,
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
        )
        out = proc.stdout + proc.stderr
        block = out.split("Job stats:")[1].split("total")[0] if "Job stats:" in out else ""
        return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", block, re.M)}

    keys = ["road_class", "condition", "param", "var_pct", "speed_kmh", "snr_db"]
    cells = errors[keys].drop_duplicates()
    want = {"estimates": len(cells), "errors_table": 1, "tables": 1}
    assert plan() == {}
    module = site / "example_wheel_balance.py"
    text = module.read_text()
    module.write_text(text + "# edited\n")
    assert plan() == want
    module.write_text(text)
    meta = site / "example_roadest_estimators-0.1.0.dist-info/METADATA"
    meta.write_text(meta.read_text().replace("Version: 0.1.0", "Version: 0.2.0"))
    assert plan() == want


def check_the_seam(wd: Path, cfg: dict, probe_dir: Path) -> None:
    """What the estimates jobs handed the probes: the blind one no truth, every recorded
    sensor, and the nominal car of the config, never a sample's true car (the responses
    artifacts' m1, k1, c1); the oracle the true road of the truth artifacts."""
    import numpy as np

    from roadest import artifact_files

    calls = [json.loads(p.read_text()) for p in probe_dir.glob("*.json")]
    blind = [c for c in calls if c["name"] == "probe"]
    oracle = [c for c in calls if c["name"] == "probe_oracle"]
    n_jobs = len(list((wd / "results/data/estimates").rglob("estimator~probe/*.parquet")))
    assert len(blind) >= n_jobs > 0 and len(oracle) >= n_jobs
    nominal = cfg["nominal_car"]
    true_cars = set()
    for path in (wd / "results/data/responses").rglob("*.parquet"):
        cols = artifact_files.read_artifact(str(path)).columns()
        true_cars |= set(zip(cols["m1"], cols["k1"], cols["c1"]))
    varied = {c for c in true_cars if c != (nominal["m1"], nominal["k1"], nominal["c1"])}
    assert varied  # the study varies the car
    for c in blind:
        assert c["truth_is_none"], c
        assert c["sensors"] == sorted(cfg["sensors"]), c
        assert all(c["car"][k] == float(v) for k, v in nominal.items()), c
        assert (c["car"]["m1"], c["car"]["k1"], c["car"]["c1"]) not in varied
        assert c["car"]["c2"] == 0.0 and c["car"]["damper_ratio"] == 1.0  # not the real car's
    sums = []
    for path in (wd / "results/data/truth").rglob("*.parquet"):
        road = artifact_files.read_artifact(str(path)).series("road", np.float32).astype(np.float64)
        sums += list(road.sum(-1))
    for c in oracle:
        assert not c["truth_is_none"] and c["sensors"] == ["a1"], c
        for s in c["truth_sums"]:
            assert np.isclose(sums, s, rtol=1e-9, atol=0).any(), s
