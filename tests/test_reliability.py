"""Reliability of the workflow, shown on the tiny config.

1. Validation: bad configs stop before any job runs, with one line naming the key and the
   allowed range, and no traceback. The workflow prints the library's message
   (common.smk calls ``roadest.config.validate``), whose line tests/test_config.py checks for
   every bad config; here a dry run checks the workflow's side for one config of each kind of
   check (:data:`WORKFLOW_BAD`).
2. Faults: a tiny run interrupted by SIGINT in the middle of the estimates stage, restarted
   and killed by SIGKILL (the whole process group) further on, resumes with the Makefile's
   ``tables`` recipe and ends with table CSVs byte-identical to an uninterrupted run.
3. Reproducibility: those resumed runs are byte-identical to the clean one; a change of
   ``shard_size`` (and of the job order: -j1 against -j2) leaves every sample unchanged.
4. Integrity: a truncated file, an artifact of another stage, or a complete shard of
   another cell planted as an errors shard stops the run with a message naming the file and
   what is wrong; the tables are not rebuilt from it.
5. Non-physical draws: with ``distribution: normal`` and a 99 % variation, the clipped
   draws (recomputed here from ``numpy.random.SeedSequence`` and the documented rule, not
   with roadest.study.seeds) are the ones marked ``bounded``, and the tables count them.
6. Numerical faults: an estimator that returns NaN for one sample gets that sample flagged
   and zeroed (library level), and the tables count it and leave it out of every statistic
   (library and workflow level).

The uninterrupted tiny run is the session fixture ``tiny_run`` of tests/conftest.py, shared
with tests/test_workflow.py.
"""

import concurrent.futures
import copy
import math
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import roadest.config
from bad_configs import BAD
from conftest import ROOT, SNAKEMAKE, TINY, copy_project, copy_run, project_env, smk, study_cells

PROFILE = ("--profile", "profiles/default")
TABLE_CSVS = [f"results/tables/table{n}.csv" for n in range(3, 9)]


def load(path):
    return yaml.safe_load(Path(path).read_text())


def with_makefile(wd: Path) -> Path:
    """Make ``wd`` a place where the project's Makefile runs: the Makefile, and a local .venv
    whose bin/ is this interpreter's and whose install stamp is newer than its inputs (so
    ``make`` never reinstalls anything)."""
    shutil.copy2(ROOT / "Makefile", wd / "Makefile")
    for name in ("environment.txt", "pyproject.toml"):
        shutil.copy2(ROOT / name, wd / name)
        os.utime(wd / name, (0, 0))
    (wd / ".venv").mkdir()
    (wd / ".venv/bin").symlink_to(Path(SNAKEMAKE).parent)
    (wd / ".venv/.installed").touch()
    return wd


def make_tables(wd: Path, configfile: str = TINY, jobs: int = 2, timeout: int = 900):
    """The Makefile's ``tables`` recipe, with the tiny configfile added to its snakemake."""
    cmd = f"{wd}/.venv/bin/snakemake {' '.join(PROFILE)} --configfile {configfile}"
    return subprocess.run(
        ["make", "--no-print-directory", "tables", f"SNAKEMAKE={cmd}", f"JOBS={jobs}"],
        cwd=wd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=project_env(wd),
    )


def csv_bytes(wd: Path) -> dict[str, bytes]:
    return {p: (wd / p).read_bytes() for p in TABLE_CSVS}


def stage_of(path: Path, wd: Path) -> str:
    return path.relative_to(wd / "results/data").parts[0]


def read_all_artifacts(wd: Path) -> int:
    """Read back every final-named artifact under results/data with its stage's checks."""
    from roadest import artifact_files

    files = sorted((wd / "results/data").rglob("*.parquet"))
    for f in files:
        artifact_files.read_artifact(str(f), stage=stage_of(f, wd))
    return len(files)


def n_estimates_artifacts(cfg) -> int:
    """Estimates artifacts of a complete run: one per cell, shard and estimator run (with
    those whose fits another reuses: ica for ica_oracle)."""
    from roadest.study import settings

    return (
        len(study_cells(cfg))
        * len(settings.run_estimators(cfg["estimators"]))
        * math.ceil(cfg["n_samples"] / cfg["shard_size"])
    )


def wheel_hop_dt_bound(cfg) -> float:
    """A tenth of the shortest undamped period of the study's vehicles at the corners of the
    variation (m1 and k1 at their extreme factors), from the eigenvalues of M^-1 K."""
    car = cfg["nominal_car"]
    p = max(float(v) for s in cfg["studies"].values() for v in s["variations_pct"])
    lo, hi = (
        (1 - p / 100, 1 + p / 100) if cfg["distribution"] == "uniform" else (0.05, 1.95)
    )  # config/README.md
    f_max = 0.0
    for fm in (lo, hi):
        for fk in (lo, hi):
            m1, k1 = car["m1"] * fm, car["k1"] * fk
            stiffness = np.array([[k1, -k1], [-k1, k1 + car["k2"]]])
            mass = np.diag([m1, car["m2"]])
            w2 = np.linalg.eigvals(np.linalg.solve(mass, stiffness)).real
            f_max = max(f_max, math.sqrt(w2.max()) / (2 * math.pi))
    return 0.1 / f_max


WORKFLOW_BAD = [
    b
    for b in BAD
    if b[0]
    in {
        "unknown key",  # the schema's keys
        "road class",  # an item of a list, its allowed values
        "snr text",  # a string where a number goes, as Snakemake's YAML loader reads it
        "snr -inf",  # YAML's special floats through Snakemake's loader
        "n_samples fractional",  # an integer setting
        "dt above wheel hop, uniform",  # a bound computed from the cars
        "estimator",  # the estimator registry
        "waviness below 1",  # a realism condition's spec
        "profile too short, CSV",  # a profile file read relative to the working directory
        "profile missing",
        "undefined condition",  # a study naming a condition
    }
]
"""The bad configs dry-run through the workflow: one of each kind of check."""


@pytest.fixture(scope="module")
def bad_config_runs(tmp_path_factory):
    """Dry-run the bad configs of :data:`WORKFLOW_BAD` (two at a time) in one fresh copy;
    id -> (config, proc)."""
    wd = copy_project(tmp_path_factory.mktemp("bad_configs"))
    base = load(ROOT / TINY)

    def run(case):
        name, change, _ = case
        cfg = copy.deepcopy(base)
        change(cfg)
        path = wd / f"bad_{BAD.index(case)}.yaml"
        path.write_text(yaml.safe_dump(cfg))
        return name, (
            cfg,
            smk(wd, *PROFILE, "tables", "-n", "--configfile", path.name, timeout=120),
        )

    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        out = dict(pool.map(run, WORKFLOW_BAD))
    return wd, out


@pytest.mark.slow
@pytest.mark.parametrize("name, change, words", WORKFLOW_BAD, ids=[b[0] for b in WORKFLOW_BAD])
def test_bad_config_fails_early_with_one_clear_line(bad_config_runs, name, change, words):
    wd, runs = bad_config_runs
    cfg, proc = runs[name]
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    assert "Traceback" not in out and 'File "' not in out, out
    lines = [x for x in out.splitlines() if x.startswith("Config error:")]
    assert len(lines) == 1, out
    for w in words:
        assert w in lines[0], (w, lines[0])
    with pytest.raises(roadest.config.ConfigError) as exc:  # the library says the same
        roadest.config.load([wd / f"bad_{[b[0] for b in BAD].index(name)}.yaml"])
    assert lines[0] == f"Config error: {exc.value}"
    if lines[0].startswith(
        f"Config error: dt = {cfg['dt']} s"
    ):  # the bound, from an independent eigen-analysis
        bound = float(lines[0].split("must be <=")[1].split()[0])
        assert bound == pytest.approx(wheel_hop_dt_bound(cfg), rel=2e-3)
        assert cfg["dt"] > bound
    assert not (wd / "results").exists()  # nothing was written
    assert not list((wd / ".snakemake").glob("incomplete/*"))


def test_there_are_at_least_15_bad_configs():
    assert len(BAD) >= 15
    assert len(WORKFLOW_BAD) == 11  # every name above is one of BAD's


@pytest.mark.slow
def test_a_bad_config_stops_a_real_run_before_any_job(tmp_path):
    """Not a dry-run: the Makefile's tables recipe itself stops, and writes nothing."""
    wd = with_makefile(copy_project(tmp_path))
    cfg = load(ROOT / TINY)
    cfg["studies"]["speed"]["speeds_kmh"] = [50, -100]
    (wd / "bad.yaml").write_text(yaml.safe_dump(cfg))
    proc = make_tables(wd, "bad.yaml", timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "Config error: studies.speed.speeds_kmh[1]" in out and "Traceback" not in out, out
    assert not (wd / "results").exists()


# ---- 2. faults, and 3. reproducibility of the resumed runs ------------------------------


def interrupt(wd: Path, sig, after: int, name: str) -> dict:
    """Run the tiny study in ``wd`` until it has more than ``after`` finished estimates
    artifacts, then signal its whole process group; what it left."""
    log = open(wd / f"{name}.log", "w")  # noqa: SIM115 (closed in the finally below)
    # A shell that starts a background job without job control sets SIGINT to "ignore", and
    # the ignore is inherited (CI may run us so); give Snakemake the default disposition back.
    proc = subprocess.Popen(
        [SNAKEMAKE, *PROFILE, "--configfile", TINY, "-j2", "tables"],
        cwd=wd,
        env=project_env(wd),
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    est = wd / "results/data/estimates"
    deadline = time.monotonic() + 600
    try:
        while not (est.exists() and len(list(est.rglob("*.parquet"))) > after):
            assert proc.poll() is None, f"the run ended before estimate {after + 1} was written"
            assert time.monotonic() < deadline
            time.sleep(0.05)
        os.killpg(proc.pid, sig)
        rc = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        log.close()
    locks = wd / ".snakemake/locks"
    return {
        "rc": rc,
        "estimates_done": len(list(est.rglob("*.parquet"))),
        "lock": list(locks.glob("*")) if locks.exists() else [],
        "artifacts_readable": read_all_artifacts(wd),  # every final-named file is complete
        "log": (wd / f"{name}.log").read_text(),
    }


@pytest.fixture(scope="session")
def interrupted_run(tiny_run, tmp_path_factory):
    """One tiny run interrupted twice in its estimates stage, by SIGINT, then (restarted) by
    SIGKILL of the whole process group, then resumed with the Makefile's tables recipe: one
    run for both faults (each resume starts from what the fault before it left). It starts
    from a copy of the finished tiny run without the estimates stage's outputs and the
    tables: the simulated signals it would make again are the same bytes (the run from
    clean stores them), so only the stage where the faults fall is run."""
    wd = tmp_path_factory.mktemp("interrupted") / "run"
    copy_run(tiny_run[0], wd)
    for stage in ("estimates", "examples", "errors"):
        shutil.rmtree(wd / "results/data" / stage)
    shutil.rmtree(wd / "results/tables")
    with_makefile(wd)
    sigint = interrupt(wd, signal.SIGINT, 0, "sigint")
    sigkill = interrupt(wd, signal.SIGKILL, sigint["estimates_done"], "sigkill")
    # a plain re-run meets the stale lock (and runs nothing)
    sigkill["plain_rerun"] = smk(wd, *PROFILE, "--configfile", TINY, "-j2", "tables")
    return wd, sigint, sigkill, make_tables(wd)


def check_resumed(wd, state, res, tiny_run):
    clean_wd, _ = tiny_run
    cfg = load(ROOT / TINY)
    assert state["rc"] != 0, state["log"][-2000:]
    assert (
        1 <= state["estimates_done"] < n_estimates_artifacts(cfg)
    )  # stopped inside the estimates stage
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert csv_bytes(wd) == csv_bytes(clean_wd)
    from roadest import artifact_files

    a = artifact_files.read_artifact(
        str(wd / "results/tables/errors.parquet"), stage="errors"
    ).frame()
    b = artifact_files.read_artifact(
        str(clean_wd / "results/tables/errors.parquet"), stage="errors"
    ).frame()
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert read_all_artifacts(wd) == len(list((clean_wd / "results/data").rglob("*.parquet")))
    assert not list((wd / ".snakemake/incomplete").glob("*"))
    assert not list((wd / ".snakemake/locks").glob("*"))


@pytest.mark.slow
def test_sigint_in_the_estimates_stage_resumes_to_identical_tables(interrupted_run, tiny_run):
    wd, state, _, resume = interrupted_run
    assert not state["lock"]  # Snakemake released its lock on SIGINT
    check_resumed(wd, state, resume, tiny_run)


@pytest.mark.slow
def test_sigkill_in_the_estimates_stage_resumes_to_identical_tables(interrupted_run, tiny_run):
    wd, sigint, state, resume = interrupted_run
    assert state["rc"] == -signal.SIGKILL
    assert state["estimates_done"] > sigint["estimates_done"]  # the restart went on
    assert state["lock"]  # a killed Snakemake leaves its lock behind ...
    plain = state["plain_rerun"].stdout + state["plain_rerun"].stderr
    assert state["plain_rerun"].returncode != 0 and "cannot be locked" in plain, plain
    check_resumed(wd, state, resume, tiny_run)  # ... which make tables removes safely (flock)


# ---- 4. integrity: a planted bad file is never taken as done ----------------------------


def plant_truncated(target: Path, wd: Path):
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    return "not a readable Parquet file"


def plant_foreign(target: Path, wd: Path):
    roads = next((wd / "results/data/roads").rglob("*.parquet"))
    shutil.copyfile(roads, target)  # a valid artifact of another stage
    return "expected a 'errors' artifact, the file is a 'roads' artifact"


def plant_other_cell(target: Path, wd: Path):
    others = sorted(
        p
        for p in (wd / "results/data/errors").rglob("estimator~wiener/shard~0.parquet")
        if p != target
    )
    shutil.copyfile(others[0], target)  # a complete errors shard of another cell
    return "(stale or foreign file)"


@pytest.mark.slow
@pytest.mark.parametrize(
    "plant",
    [plant_truncated, plant_foreign, plant_other_cell],
    ids=["truncated", "foreign stage", "other cell"],
)
def test_a_bad_errors_shard_stops_the_run_naming_the_file(tiny_run, tmp_path, plant):
    clean_wd, _ = tiny_run
    wd = tmp_path / "wd"
    shutil.copytree(clean_wd, wd, symlinks=True, ignore=shutil.ignore_patterns("report.html"))
    with_makefile(wd)
    before = csv_bytes(wd)
    target = sorted((wd / "results/data/errors").rglob("estimator~wiener/shard~0.parquet"))[-1]
    what = plant(target, wd)
    proc = make_tables(wd, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-3000:]
    rel = str(target.relative_to(wd))
    assert any(rel in line and what in line for line in out.splitlines()), out[-3000:]
    assert csv_bytes(wd) == before  # no table was rebuilt from the bad file


# ---- 3, 5, 6: a one-cell study with a normal distribution and a diverging estimator -----

PROBE = '''"""Test-only estimator (tests/test_reliability.py): wiener, but NaN for the sample of its
batch with the strongest a1, i.e. a divergence on one sample."""
import numpy as np

from . import get, register


@register("diverge_probe", sensors=("a1",))
def diverge_probe(observed, dt, speed, car, truth=None):
    road, _ = get("wiener").func(observed, dt, speed, car, None)
    road = np.array(road, dtype=float)
    road[int(np.argmax(np.std(observed["a1"], axis=1)))] = np.nan
    return road, {"flag": np.zeros(road.shape[0], dtype=bool)}
'''
VAR = 99.0
N_SAMPLES = 4


def normal_factor(seed: int, sample: int, var_pct: float) -> tuple[float, bool]:
    """m1's factor of one sample, recomputed from the documented rule (config/README.md):
    z from SeedSequence(seed, spawn_key=(vehicle stage, sample)), factor 1 + p/300 z,
    clipped to [0.05, 1.95]."""
    from roadest.study.seeds import STAGE_IDS

    z = np.random.default_rng(
        np.random.SeedSequence(seed, spawn_key=(STAGE_IDS["vehicle"], sample))
    ).standard_normal(3)[0]
    raw = 1.0 + var_pct / 300.0 * z
    clipped = min(max(raw, 0.05), 1.95)
    return clipped, clipped != raw


def one_cell_config(shard_size: int) -> dict:
    """One cell (road C, m varied by 99 %, normal, 54 km/h, clean) shared by the three studies,
    with a seed whose first samples include a clipped draw and an unclipped one."""
    cfg = load(ROOT / TINY)
    bounded = lambda s: [normal_factor(s, i, VAR)[1] for i in range(N_SAMPLES)]  # noqa: E731
    seed = next(s for s in range(10_000) if 0 < sum(bounded(s)) < N_SAMPLES)
    cell = {
        "road_classes": ["C"],
        "parameters": ["m"],
        "variations_pct": [VAR],
        "speeds_kmh": [54],
        "snr_db": ["inf"],
    }
    cfg.update(
        seed=seed,
        n_samples=N_SAMPLES,
        shard_size=shard_size,
        distribution="normal",
        road_length_m=20,
        estimators=["wiener", "diverge_probe"],
        # every study of the default config (an overlay merges into its studies, and into
        # the realism study's conditions list) at this cell, in the paper's world
        studies={
            k: {**cell, "conditions": ["paper"]}
            for k in ("uncertainty", "speed", "noise", "realism")
        },
        figure_cell={"param": "m", "var_pct": VAR, "speed_kmh": 54, "snr_db": "inf"},
    )
    return cfg


def one_cell_run(tmp_path_factory, shard_size, jobs, block=None):
    wd = copy_project(tmp_path_factory.mktemp(f"one_cell_{shard_size}"))
    (wd / "scripts/roadest/estimators/diverge_probe.py").write_text(PROBE)
    cfg = one_cell_config(shard_size)
    (wd / "one_cell.yaml").write_text(yaml.safe_dump(cfg))
    env = project_env(wd) if block is None else project_env(wd, ROADEST_BLOCK_SAMPLES=str(block))
    proc = subprocess.run(
        [SNAKEMAKE, *PROFILE, "--configfile", "one_cell.yaml", f"-j{jobs}", "tables"],
        cwd=wd,
        capture_output=True,
        text=True,
        timeout=900,
        env=env,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    from roadest import artifact_files

    errors = artifact_files.read_artifact(
        str(wd / "results/tables/errors.parquet"), stage="errors"
    ).frame()
    return (
        wd,
        cfg,
        errors.sort_values(
            ["road_class", "condition", "param", "var_pct", "speed_kmh", "snr_db", "estimator"]
            + ["sample"]
        ).reset_index(drop=True),
    )


@pytest.fixture(scope="session")
def one_cell_whole(tmp_path_factory):
    return one_cell_run(tmp_path_factory, N_SAMPLES, 2)  # one shard, two jobs at a time


@pytest.fixture(scope="session")
def one_cell_split(tmp_path_factory):
    # shards of 3 and 1, one job at a time, every stage in blocks of one sample
    return one_cell_run(tmp_path_factory, 3, 1, block=1)


@pytest.mark.slow
def test_shard_size_block_size_and_job_order_leave_every_sample_unchanged(
    one_cell_whole, one_cell_split
):
    _, _, a = one_cell_whole
    _, _, b = one_cell_split
    assert (a["shard"] == 0).all() and set(b["shard"]) == {0, 1}  # the partition did change
    cols = [c for c in a.columns if c != "shard"]
    w = a["estimator"] == "wiener"
    pd.testing.assert_frame_equal(a.loc[w, cols], b.loc[w, cols], check_exact=True)
    # the probe diverges on one sample per batch (so on every sample in blocks of one):
    # compare the samples neither run flagged, and the flags where the batches coincide
    probe = a["estimator"] == "diverge_probe"
    assert b.loc[probe, "flag"].all() and a.loc[probe, "flag"].sum() == 1
    ok = probe & ~a["flag"] & ~b["flag"]
    pd.testing.assert_frame_equal(a.loc[ok, cols], b.loc[ok, cols], check_exact=True)
    for col in ("sample", "bounded", "m1", "k1", "c1", "iri_true", "class_true"):
        assert a[col].equals(b[col]), col


@pytest.mark.slow
def test_clipped_normal_draws_are_bounded_and_counted_in_the_tables(one_cell_whole):
    wd, cfg, errors = one_cell_whole
    m1 = cfg["nominal_car"]["m1"]
    want = [normal_factor(cfg["seed"], i, VAR) for i in range(N_SAMPLES)]
    n_bounded = sum(b for _, b in want)
    assert 0 < n_bounded < N_SAMPLES
    for est, rows in errors.groupby("estimator"):
        assert rows["sample"].tolist() == list(range(N_SAMPLES))
        np.testing.assert_allclose(rows["m1"], [m1 * f for f, _ in want], rtol=1e-12)
        assert rows["bounded"].tolist() == [b for _, b in want], est
        assert (rows["k1"] == cfg["nominal_car"]["k1"]).all() and (
            rows["c1"] == cfg["nominal_car"]["c1"]
        ).all()
    assert set(errors.loc[errors["bounded"], "m1"]) <= {0.05 * m1, 1.95 * m1}
    t4 = pd.read_csv(
        wd / "results/tables/table4.csv"
    )  # Table 4: the m study, one row per estimator
    assert len(t4) == len(cfg["estimators"])
    assert (t4["bounded"] == n_bounded).all(), t4
    assert (t4["n"] == N_SAMPLES).all()


@pytest.mark.slow
def test_a_diverging_sample_is_flagged_counted_and_left_out(one_cell_whole):
    wd, cfg, errors = one_cell_whole
    probe = errors[errors["estimator"] == "diverge_probe"]
    wiener = errors[errors["estimator"] == "wiener"]
    assert probe["flag"].sum() == 1 and not wiener["flag"].any()  # one sample, the run went on
    assert (
        np.isfinite(probe[["relative_error", "rms_error", "iri_est"]]).all().all()
    )  # zeroed, not NaN
    t4 = pd.read_csv(wd / "results/tables/table4.csv").set_index("estimator")
    assert t4.loc["diverge_probe", "flagged"] == 1 and t4.loc["wiener", "flagged"] == 0
    used = probe.loc[~probe["flag"], "relative_error"]
    assert t4.loc["diverge_probe", "mean"] == pytest.approx(used.mean(), rel=1e-12)
    # the other samples are wiener's own numbers (the probe is wiener elsewhere)
    ok = ~probe["flag"].to_numpy()
    np.testing.assert_array_equal(
        probe["relative_error"].to_numpy()[ok], wiener["relative_error"].to_numpy()[ok]
    )


# ---- 6. numerical faults at the library level ---------------------------------------------


@pytest.fixture
def nan_estimator(monkeypatch):
    """A test-only estimator registered in this process (and unregistered after the test):
    the finite map ``-a1 dt**2`` of its input, but NaN in row 1 and +inf in row 3."""
    from roadest import estimators

    monkeypatch.setattr(estimators, "REGISTRY", dict(estimators.REGISTRY))
    monkeypatch.setattr(estimators, "NAMES", list(estimators.NAMES))

    def raw(observed, dt, speed, car, truth=None):
        road = -np.asarray(observed["a1"], float) * dt**2
        road[1, 10] = np.nan
        if road.shape[0] > 3:
            road[3, :] = np.inf
        return road, {"flag": np.zeros(road.shape[0], bool)}

    estimators.register("nan_probe", sensors=("a1",))(raw)
    return raw


def test_estimate_with_info_flags_and_zeroes_a_diverged_sample(nan_estimator):
    from roadest import estimators, vehicle

    rng = np.random.default_rng(7)
    a1 = rng.standard_normal((5, 400))
    car = vehicle.QuarterCar(m1=372, m2=59, k1=36540, k2=242000, c1=3300)
    road, info = estimators.estimate_with_info("nan_probe", {"a1": a1}, 1e-3, 15.0, car)
    assert info["flag"].tolist() == [False, True, False, True, False]
    assert np.isfinite(road).all()
    assert (road[[1, 3]] == 0).all()
    np.testing.assert_array_equal(road[[0, 2, 4]], -a1[[0, 2, 4]] * 1e-6)


def test_report_counts_flagged_and_non_finite_samples_and_leaves_them_out():
    from roadest import report

    rng = np.random.default_rng(3)
    n = 6
    err = rng.uniform(1, 50, n)
    flag = np.zeros(n, bool)
    flag[2] = True  # flagged by its estimator (its metric is whatever the zeroed road gave)
    err[4] = np.nan  # not flagged, but the metric is not finite
    frame = pd.DataFrame(
        {
            "road_class": "C",
            "param": "m",
            "var_pct": 60.0,
            "speed_kmh": 54.0,
            "snr_db": math.inf,
            "sensors": "a1",
            "estimator": "wiener",
            "oracle": False,
            "sample": np.arange(n, dtype=np.int64),
            "shard": np.zeros(n, np.int64),
            "relative_error": err,
            "rms_error": err,
            "gd_error": err,
            "correlation": 0.5,
            "flag": flag,
            "converged": True,
            "bounded": np.arange(n) % 3 == 0,
            "m1": 372.0,
            "k1": 36540.0,
            "c1": 3300.0,
            "iri_true": 2.0,
            "iri_est": 2.2,
            "iri_error": 10.0,
            "class_true": "C",
            "class_est": "C",
            "class_hit": True,
        }
    )
    s = report.summarize(frame, "relative_error").iloc[0]
    keep = np.array([0, 1, 3, 5])
    assert s["n"] == n and s["flagged"] == 2 and s["bounded"] == 2
    assert s["mean"] == pytest.approx(err[keep].mean(), rel=1e-12)
    assert s["min"] == err[keep].min() and s["max"] == err[keep].max()
    assert s["median"] == pytest.approx(np.median(err[keep]), rel=1e-12)
    assert s["p95"] == pytest.approx(np.percentile(err[keep], 95), rel=1e-12)


# ---- 3. a sample's numbers do not depend on the batch it is computed in (library level) --


def _roads(rows=7, n=4000, seed=11):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.standard_normal((rows, n)), axis=1) * 1e-4  # a rough random-walk road, m


def test_psd_is_scipy_welch_and_batch_invariant():
    import scipy.signal

    from roadest import iso8608

    x = _roads()
    dx = 0.02
    n, g = iso8608.psd(x, dx)
    n_ref, g_ref = scipy.signal.welch(
        x, fs=1 / dx, nperseg=min(x.shape[-1], 4096), detrend="linear", axis=-1
    )
    np.testing.assert_array_equal(n, n_ref)
    np.testing.assert_allclose(g, g_ref, rtol=1e-10, atol=1e-14 * g_ref.max())
    for k in (1, 2, 3, 5):
        np.testing.assert_array_equal(iso8608.psd(x[:k], dx)[1], g[:k])
    np.testing.assert_array_equal(np.stack([iso8608.psd(r, dx)[1] for r in x]), g)
    gd = iso8608.fit_gd_n0(x, dx)
    np.testing.assert_array_equal([iso8608.fit_gd_n0(r, dx) for r in x], gd)


def test_metrics_and_iri_of_a_sample_do_not_depend_on_the_batch():
    from roadest import iri, metrics

    true = _roads()
    est = true + np.random.default_rng(5).standard_normal(true.shape) * 2e-4
    dt, v = 1e-3, 15.0
    batch = metrics.all_metrics(true, est, dt, v, (0.05, 1.0), 10.0)
    for i in range(true.shape[0]):
        one = metrics.all_metrics(true[i : i + 1], est[i : i + 1], dt, v, (0.05, 1.0), 10.0)
        for name in metrics.NAMES:
            assert one[name][0] == batch[name][i], (name, i)
    np.testing.assert_array_equal(
        [iri.iri(r[None], v * dt)[0] for r in true], iri.iri(true, v * dt)
    )


def _estimator_names():
    """Every estimator that runs on a recording alone (calibrated needs the study's reference
    drives, made per sample: tests/test_realcar.py)."""
    from roadest import estimators

    return [n for n in estimators.NAMES if not estimators.get(n).reference]


# What a batch may change in a sample's estimate: wiener, ica and kalman sum their spectral
# bins in C order and give the same bits in any batch here, but the linear algebra behind
# the estimators (BLAS, its kernels and thread count, SIMD or scalar paths taken by an
# element's place in memory) is free to round differently on another machine. Measured,
# largest |batch - single| over these 5 samples (road rms 1.4 to 3.9 mm): wiener, ica,
# kalman 0 here; adaptive 2.1e-15 m here, 2.3e-10 m on another machine (1.7e-7 of the
# smallest rms). Asserted: a sample's estimate does not depend on its batch to 1e-6 of its
# road's rms, six times the largest difference measured anywhere and a hundred times below
# the 0.01 % a relative error would have to move to show in a table.
BATCH_RTOL = 1e-6


@pytest.mark.parametrize("name", _estimator_names())
def test_an_estimate_does_not_depend_on_the_batch(name):
    from roadest import estimators, vehicle

    est = estimators.get(name)
    true = _roads(rows=5)
    dt, v = 1e-3, 15.0
    car = vehicle.QuarterCar(m1=372, m2=59, k1=36540, k2=242000, c1=3300)
    signals = vehicle.simulate(car, true, dt).sensors()
    obs = {s: signals[s] for s in est.sensors}
    truth = true if est.oracle else None
    batch, _ = estimators.estimate_with_info(name, obs, dt, v, car, truth)
    for i in range(true.shape[0]):
        one, _ = estimators.estimate_with_info(
            name,
            {s: o[i : i + 1] for s, o in obs.items()},
            dt,
            v,
            car,
            None if truth is None else truth[i : i + 1],
        )
        np.testing.assert_allclose(
            one[0],
            batch[i],
            rtol=0,
            atol=BATCH_RTOL * np.std(true[i]),
            err_msg=f"{name}, sample {i}",
        )
