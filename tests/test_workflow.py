"""Tests of the Snakemake workflow: format and lint, the planned DAG, and a
tiny end-to-end run (tests/config/tiny.yaml) in a temporary copy of the workdir, followed
by re-planning checks (nothing to do; one more SNR value; one estimator's source touched).
Bad configs are tested in tests/test_reliability.py.

The expected job counts are computed here from the config's lists, independently of the
workflow's own helpers.
"""

import io
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import copy_project, copy_run, shared_condition, study_cells
from conftest import smk as run_snakemake

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SNAKEMAKE = str(BIN / "snakemake")
TINY = "tests/config/tiny.yaml"


def smk(workdir, *args, check=True, timeout=600):
    """:func:`conftest.smk`, failing on an error by default."""
    return run_snakemake(workdir, *args, check=check, timeout=timeout)


def planned(workdir, configfile, target="tables"):
    """Jobs per rule that a dry-run plans (empty when there is nothing to do)."""
    proc = smk(workdir, target, "-n", "--configfile", configfile, "--quiet", "rules")
    text = proc.stdout + proc.stderr
    if "Nothing to be done" in text:
        return {}
    block = text.split("Job stats:")[1].split("total")[0]
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", block, re.M)}


def extra_cells(cfg, cells) -> list:
    """(cell, estimator) pairs a study adds on its own conditions (``extra_estimators``)."""
    return sorted(
        (cell, e)
        for spec in cfg["studies"].values()
        for e, conds in (spec.get("extra_estimators") or {}).items()
        for cell in study_cells({"studies": {"one": spec}})
        if cell[5] in conds and cell in set(cells)
    )


def expected_jobs(cfg, cells=None):
    """Jobs per rule from the config's lists (the product of every study's lists)."""
    if cells is None:
        cells = study_cells(cfg)
    shards = math.ceil(cfg["n_samples"] / cfg["shard_size"])

    def cond(c, stage):
        return shared_condition(cfg, c[5], stage)

    def recorder(c):
        return bool((cfg.get("conditions") or {}).get(c[5], {}).get("recorder"))

    extra = extra_cells(cfg, cells)
    jobs = {
        "roads": len({(c[0], cond(c, "roads")) for c in cells}) * shards,
        "responses": len({(c[0], cond(c, "responses"), *c[1:4]) for c in cells}) * shards,
        # one per (road class, condition, speed)
        "truth": len({(c[0], cond(c, "truth"), c[3]) for c in cells}) * shards,
        # clean cells with the ideal recorder observe the responses
        "noisy": len([c for c in cells if c[4] != math.inf or recorder(c)]) * shards,
        # one job per cell and shard runs and scores every estimator
        "estimates": len(cells) * shards,
        "errors_table": 1,
        "tables": 1,
    }
    if extra:  # one more job per cell and shard where a study adds an estimator
        jobs["estimates_extra"] = len({c for c, _ in extra}) * shards
    return jobs


def load(path):
    return yaml.safe_load(Path(path).read_text())


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return copy_project(tmp_path_factory.mktemp("wf"))


# ---- static checks --------------------------------------------------------------------


def test_snakefmt_check():
    proc = subprocess.run(
        [str(BIN / "snakefmt"), "--check", "Snakefile", "workflow/rules"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize(
    "args", [("check",), ("format", "--check")], ids=["ruff-check", "ruff-format"]
)
def test_python_is_ruff_clean(args):
    """The Python of the project passes ``ruff check`` and ``ruff format --check``
    (pyproject.toml's settings, line length 100), as ``make lint`` runs them."""
    proc = subprocess.run(
        [str(BIN / "ruff"), *args, "scripts", "tests", "benchmarks", "docs"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.heavy
def test_lint_is_clean(workdir):
    proc = smk(workdir, "--lint", "--configfile", TINY, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Congratulations, your workflow is in a good condition" in proc.stdout + proc.stderr


@pytest.mark.heavy
def test_default_config_plans_the_expected_jobs(workdir, tmp_path):
    cfg = load(ROOT / "config/config.yaml")
    from roadest import estimators

    missing = [e for e in cfg["estimators"] if e not in estimators.NAMES]
    if missing:
        pytest.skip(f"default estimators not registered yet: {missing}")
    jobs = planned(workdir, "config/config.yaml")
    assert jobs == expected_jobs(cfg)
    shards = math.ceil(cfg["n_samples"] / cfg["shard_size"])
    # the paper's 45 cells and the realism study's, whose paper cell is the noise study's
    n_realism = len(cfg["studies"]["realism"]["conditions"]) - 1
    assert expected_jobs(cfg)["estimates"] == (45 + n_realism) * shards


@pytest.mark.heavy
def test_dag_follows_the_config_lists(workdir, tmp_path):
    """Shard count, estimator list and a shared cell change the plan as the lists say."""
    cfg = load(ROOT / TINY)
    cfg["n_samples"], cfg["shard_size"] = 5, 2  # 3 shards, the last one short
    cfg["studies"]["noise"]["snr_db"] = ["inf", 9.5]  # (.., mkc, 60, 54, inf) shared with
    cfg["studies"]["speed"]["speeds_kmh"] = [54, 100]  # the speed study: planned once
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert planned(workdir, str(path)) == expected_jobs(cfg)


# ---- a tiny end-to-end run, then re-planning -------------------------------------------


@pytest.fixture(scope="module")
def tiny_run(tiny_run, tmp_path_factory):
    """A copy of the session's clean tiny run (conftest.py), which these tests change."""
    clean, proc = tiny_run
    return copy_run(clean, tmp_path_factory.mktemp("wf_run") / "wd"), proc


@pytest.mark.slow
def test_tiny_run_writes_the_tables(tiny_run):
    wd, _ = tiny_run
    cfg = load(wd / TINY)
    from roadest import artifact_files

    errors = artifact_files.read_artifact(
        str(wd / "results/tables/errors.parquet"), stage="errors"
    ).frame()
    keys = ["road_class", "condition", "param", "var_pct", "speed_kmh", "snr_db"]
    n_cells = len({tuple(r) for r in errors[keys].to_numpy()})
    assert n_cells == len(study_cells(cfg))
    extra = extra_cells(cfg, study_cells(cfg))
    assert len(errors) == (n_cells * len(cfg["estimators"]) + len(extra)) * cfg["n_samples"]
    assert set(errors["estimator"]) == set(cfg["estimators"]) | {e for _, e in extra}
    assert list(errors.columns) == list(artifact_files.ERRORS_COLUMNS)
    assert (errors["sensors"] == "+".join(cfg["sensors"])).all()
    assert (
        errors.groupby([*keys, "estimator"])["sample"]
        .apply(sorted)
        .map(list)
        .eq([list(range(cfg["n_samples"]))] * (n_cells * len(cfg["estimators"]) + len(extra)))
        .all()
    )
    ok = ~errors["flag"]
    assert (
        np.isfinite(
            errors.loc[
                ok,
                ["relative_error", "rms_error", "gd_error", "correlation", "iri_true", "iri_est"],
            ]
        )
        .all()
        .all()
    )
    for n in range(3, 10):
        for ext in ("csv", "md", "tex"):
            assert (wd / f"results/tables/table{n}.{ext}").stat().st_size > 0
    t9 = pd.read_csv(wd / "results/tables/table9.csv")
    assert list(t9["condition"].drop_duplicates()) == cfg["studies"]["realism"]["conditions"]
    assert {e.split(" (oracle")[0] for e in t9["estimator"]} == set(cfg["estimators"]) | {
        e for _, e in extra
    }
    for stem in ("fig_realism", "fig_errors_realism"):
        assert (wd / f"results/figures/{stem}.png").stat().st_size > 1000
    t3 = (wd / "results/tables/table3.csv").read_text()
    for label in [
        "Min",
        "Average",
        "Max",
        *cfg["estimators"],
        *cfg["studies"]["uncertainty"]["road_classes"],
    ]:
        assert label in t3, label
    t7 = pd.read_csv(wd / "results/tables/table7.csv")
    assert len(t7) > 0
    t8 = (wd / "results/tables/table8.csv").read_text()
    for snr in cfg["studies"]["noise"]["snr_db"]:
        assert str(snr) in t8
    for stem in ("fig4_observed", "fig5_profiles", "fig_road_psd", "fig_convergence"):
        assert (wd / f"results/figures/{stem}.png").stat().st_size > 1000
    logs = list((wd / "results/logs").rglob("*.log"))
    benches = list((wd / "results/benchmarks").rglob("*.tsv"))
    n_jobs = sum(expected_jobs(cfg).values()) + 1  # + figures
    assert len(logs) == len(benches) == n_jobs
    assert not list((wd / "results").rglob(".*.tmp"))  # no temporary file left behind


@pytest.mark.slow
def test_report_has_a_caption_for_every_table_and_figure(tiny_run):
    wd, _ = tiny_run
    smk(wd, "--configfile", TINY, "--report", "results/report.html")
    html = (wd / "results/report.html").read_text(errors="replace")
    captions = sorted((wd / "workflow/report").glob("*.rst"))
    stems = {p.stem for p in captions}
    assert {f"table{n}" for n in range(3, 10)} <= stems
    assert {"fig4_observed", "fig5_profiles", "fig_road_psd", "fig_convergence"} <= stems
    for name in ("table3.csv", "table8.csv", "fig4_observed.png", "fig5_profiles.png"):
        assert name in html, name


@pytest.mark.slow
def test_after_the_run_nothing_is_left_to_do(tiny_run):
    wd, _ = tiny_run
    assert planned(wd, TINY, "all") == {}


@pytest.mark.slow
def test_one_more_snr_replans_only_the_new_cells(tiny_run, tmp_path):
    wd, _ = tiny_run
    cfg = load(wd / TINY)
    noise = cfg["studies"]["noise"]
    noise["snr_db"] = list(noise["snr_db"]) + [20.5]
    path = tmp_path / "more.yaml"
    path.write_text(yaml.safe_dump(cfg))
    new = {
        (r, p, float(v), float(s), 20.5, "paper")
        for r in noise["road_classes"]
        for p in noise["parameters"]
        for v in noise["variations_pct"]
        for s in noise["speeds_kmh"]
    }
    want = expected_jobs(cfg, cells=new)
    del (
        want["roads"],
        want["responses"],
        want["truth"],
    )  # the clean responses and true roads exist already
    assert planned(wd, str(path)) == want


@pytest.mark.slow
def test_editing_one_estimator_recomputes_only_it_and_the_metrics_rescore_only(tiny_run):
    """Snakemake 9 checks an input that looks newer against its stored checksum, so a bare
    ``touch`` re-plans nothing (nothing changed). An edit of an estimator's module and one of
    the metrics re-plan every cell's estimates job (one job runs and scores all of a cell's
    estimators). Each job recomputes the estimators of that module only: the others'
    estimates and examples keep their bytes (Snakemake touches every output of a job that
    ran, so their times change), and every estimator's errors are scored again, from the
    stored estimates for the others (the same numbers: both edits are comments)."""
    wd, _ = tiny_run
    cfg = load(wd / TINY)
    from roadest import estimators
    from roadest.study import settings

    def source_of(e):
        return wd / "scripts" / Path(*estimators.get(e).module.split(".")).with_suffix(".py")

    def imports(e, mod):  # does estimator e's module import module mod (relative or absolute)?
        return re.search(
            rf"(from \.|estimators\.){mod}\b|from \. import .*\b{mod}\b", source_of(e).read_text()
        )

    # A module that no other estimator of the run imports (ica imports wiener); every
    # estimator it defines is recomputed (ica.py defines ica and ica_oracle).
    names = settings.run_estimators(cfg["estimators"])
    name = next(e for e in names if not any(imports(o, source_of(e).stem) for o in names if o != e))
    source, metrics = source_of(name), wd / "scripts/roadest/metrics.py"
    mine = {e for e in names if source_of(e) == source}
    data = wd / "results/data"
    before = {f: f.read_bytes() for f in data.rglob("*.parquet")}
    saved = {f: (f.read_text(), f.stat()) for f in (source, metrics)}
    try:
        os.utime(source)  # a bare touch: newer than every output, the same content
        assert planned(wd, TINY) == {}
        source.write_text(saved[source][0] + "\n# edited by test_workflow\n")
        every = expected_jobs(cfg)  # every cell's estimates, then the tables
        del every["roads"], every["responses"], every["truth"], every["noisy"]
        want = dict(every)
        if not mine & {e for _, e in extra_cells(cfg, study_cells(cfg))}:
            want.pop("estimates_extra", None)  # the extra estimators' jobs
        assert planned(wd, TINY) == want
        metrics.write_text(saved[metrics][0] + "\n# edited by test_workflow\n")
        assert planned(wd, TINY) == every
        smk(wd, "--profile", "profiles/default", "--configfile", TINY, "-j2", "tables")
    finally:
        for f, (text, st) in saved.items():
            f.write_text(text)
            os.utime(f, (st.st_atime, st.st_mtime))
    after = {f: f.read_bytes() for f in data.rglob("*.parquet")}
    assert set(after) == set(before)
    changed = {f for f in after if after[f] != before[f]}
    recomputed = {f for f in after if any(f"estimator~{e}/" in str(f) for e in mine)}
    rescored = {f for f in after if "/errors/" in str(f)}
    assert changed == recomputed | rescored, sorted(map(str, changed ^ (recomputed | rescored)))[:4]
    for f in rescored:  # the edits were comments: the errors are the same numbers
        old = pd.read_parquet(io.BytesIO(before[f]))
        pd.testing.assert_frame_equal(pd.read_parquet(f), old, check_exact=True)
    # and with the sources restored, the next run recomputes that estimator again and
    # re-scores every estimator
    assert planned(wd, TINY) == every


@pytest.mark.slow
def test_simulate_gives_the_numbers_the_artifacts_hold(tiny_run):
    """roadest.study.simulate, outside Snakemake, for sample indices in any order, gives
    exactly (bit for bit) the roads, responses, true cars, true roads and observed signals the
    workflow stored for those samples."""
    from roadest import artifact_files as rio
    from roadest import config
    from roadest.study import design, settings, simulate

    wd, _ = tiny_run
    cfg = config.load([wd / TINY])
    cells = [c for c in design.cells(cfg) if np.isfinite(c.snr_db)][:2]
    for cell in cells:
        n = settings.shard_settings(cfg, 0)["sample_stop"]
        sim = simulate(cfg, cell, list(range(n))[::-1])
        w = cell.wildcards()
        resp_cond = settings.stage_condition(cfg, cell.condition, "responses")
        cell_path = "param~{param}/var~{var}/speed~{speed}".format(**w)
        data = wd / "results/data"
        resp = rio.read_artifact(
            str(data / f"responses/road~{w['road']}/cond~{resp_cond}/{cell_path}/shard~0.parquet"),
            stage="responses",
        )
        noisy = rio.read_artifact(
            str(
                data
                / f"noisy/road~{w['road']}/cond~{w['cond']}/{cell_path}/snr~{w['snr']}/shard~0.parquet"
            ),
            stage="noisy",
        )
        for k in cfg.sensors:
            np.testing.assert_array_equal(sim.responses[k][::-1], resp.series(k, np.float32))
            np.testing.assert_array_equal(sim.observed[k][::-1], noisy.series(k, np.float32))
        np.testing.assert_array_equal(np.asarray(sim.car.m1)[::-1], resp.columns()["m1"])
