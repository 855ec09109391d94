"""Tests of the study's layout and bookkeeping: cells and shards (roadest.study.design), seeds and
vehicle variation draws (roadest.study.seeds), each stage's settings (roadest.study.settings) and the
library sources of each stage (scripts/roadest/study/sources.py)."""

import itertools
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
import yaml

from roadest import metrics, vehicle
from roadest.study import design, seeds, settings, sources

ROOT = Path(__file__).resolve().parents[1]


def load(name="config/config.yaml"):
    return yaml.safe_load((ROOT / name).read_text())


def test_default_cells_are_the_union_of_the_studies():
    cfg = load()
    per_study = design.study_cells(cfg)
    # Independent count: the product of each study's list lengths.
    for name, spec in cfg["studies"].items():
        expected = math.prod(
            len(spec[k])
            for k in ("road_classes", "parameters", "variations_pct", "speeds_kmh", "snr_db")
        ) * len(spec.get("conditions", ["paper"]))
        assert len(per_study[name]) == expected
    union = {c for cs in per_study.values() for c in cs}
    assert design.cells(cfg) == sorted(union)
    # the paper's 45 cells, and the realism study's but its paper cell (the noise study's)
    assert len(design.cells(cfg)) == 45 + len(cfg["studies"]["realism"]["conditions"]) - 1


def test_shared_cells_are_counted_once():
    cfg = load()
    cfg["studies"]["noise"]["snr_db"] = ["inf", 9.5]
    cfg["studies"]["speed"]["speeds_kmh"] = [54, 100]
    # (A/C/E, mkc, 60, 54, inf) is now in both the speed and the noise study.
    shared = {(r, "mkc", 60.0, 54.0, math.inf, "paper") for r in "ACE"}
    shared.add(("C", "mkc", 60.0, 54.0, 9.5, "paper"))  # noise and realism
    cells = design.cells(cfg)
    keys = [(c.road_class, c.param, c.var_pct, c.speed_kmh, c.snr_db, c.condition) for c in cells]
    assert len(keys) == len(set(keys))
    assert shared <= set(keys)
    n_total = sum(len(v) for v in design.study_cells(cfg).values())
    assert len(cells) == n_total - len(shared)


@pytest.mark.parametrize(
    "value, text",
    [
        (60, "60"),
        (60.0, "60"),
        (9.5, "9.5"),
        (0.9, "0.9"),
        ("inf", "inf"),
        (".inf", "inf"),
        (math.inf, "inf"),
        (3.25, "3.25"),
    ],
)
def test_fmt_writes_values_as_in_the_config(value, text):
    assert design.fmt(value) == text
    assert design.to_float(design.fmt(value)) == design.to_float(value)


@pytest.mark.parametrize("bad", ["abc", None, True, [1]])
def test_to_float_rejects_non_numbers(bad):
    with pytest.raises(ValueError, match="expected a number"):
        design.to_float(bad)


@pytest.mark.parametrize("n, size", [(500, 50), (7, 3), (1, 1), (10, 20)])
def test_shards_partition_the_samples(n, size):
    k = design.n_shards(n, size)
    assert k == math.ceil(n / size)
    covered = list(
        itertools.chain.from_iterable(range(*design.shard_range(s, n, size)) for s in range(k))
    )
    assert covered == list(range(n))
    with pytest.raises(ValueError, match="shard must be in"):
        design.shard_range(k, n, size)


def test_sample_rng_is_keyed_by_sample_not_by_order():
    a = seeds.sample_rng(2024, "roads", (2,), 7).standard_normal(5)
    # Drawing other samples first (another job order or shard size) changes nothing.
    for i in range(7):
        seeds.sample_rng(2024, "roads", (2,), i).standard_normal(5)
    b = seeds.sample_rng(2024, "roads", (2,), 7).standard_normal(5)
    np.testing.assert_array_equal(a, b)
    others = [
        seeds.sample_rng(2024, "roads", (2,), 8),
        seeds.sample_rng(2025, "roads", (2,), 7),
        seeds.sample_rng(2024, "noise", (2,), 7),
        seeds.sample_rng(2024, "roads", (3,), 7),
    ]
    for rng in others:
        assert not np.array_equal(a, rng.standard_normal(5))


def test_sample_rng_rejects_bad_keys():
    with pytest.raises(ValueError, match="stage"):
        seeds.sample_rng(1, "nope", (), 0)
    with pytest.raises(ValueError, match="non-negative"):
        seeds.sample_rng(1, "roads", (-1,), 0)


def test_noise_keys_differ_per_cell_and_sensor():
    c1 = design.Cell("C", "mkc", 60.0, 54.0, 9.5)
    c2 = design.Cell("C", "mkc", 60.0, 54.0, 3.5)
    keys = {seeds.noise_key(c, s) for c in (c1, c2) for s in ("a1", "a2", "deflection")}
    assert len(keys) == 6


def test_uniform_draws_follow_u_minus_one_one():
    u = seeds.standard_draws(7, np.arange(3000), "uniform")
    assert u.shape == (3000, 3)
    for j in range(3):
        assert scipy.stats.kstest(u[:, j], scipy.stats.uniform(loc=-1, scale=2).cdf).pvalue > 1e-3
    # The three parameters' draws are independent of each other.
    r = np.corrcoef(u.T)[np.triu_indices(3, 1)]
    assert np.all(np.abs(r) < 4 / np.sqrt(3000))


def test_common_random_numbers_across_variations():
    samples = np.arange(200)
    draws = seeds.standard_draws(11, samples, "uniform")
    f20, b20 = seeds.variation_factors(draws, "m", 20, "uniform")
    f60, b60 = seeds.variation_factors(draws, "m", 60, "uniform")
    # Same u at 20 and 60 %: the deviations scale by exactly 3.
    np.testing.assert_allclose(f60["m1"] - 1, 3 * (f20["m1"] - 1), rtol=1e-12)
    assert np.all(np.abs(f60["m1"] - 1) <= 0.6) and not b60.any() and not b20.any()
    np.testing.assert_array_equal(f60["k1"], 1.0)
    np.testing.assert_array_equal(f60["c1"], 1.0)
    # The same draws in every cell, also when drawn for a subset of the samples.
    np.testing.assert_array_equal(seeds.standard_draws(11, samples[50:60], "uniform"), draws[50:60])


def test_each_parameter_set_varies_its_fields():
    draws = seeds.standard_draws(3, np.arange(50), "uniform")
    for param, fields in seeds.PARAM_FIELDS.items():
        f, _ = seeds.variation_factors(draws, param, 40, "uniform")
        for name in seeds.VARIED:
            varies = not np.all(f[name] == 1.0)
            assert varies == (name in fields), (param, name)
    f, _ = seeds.variation_factors(draws, "mkc", 40, "uniform")
    k, _ = seeds.variation_factors(draws, "k", 40, "uniform")
    np.testing.assert_array_equal(f["k1"], k["k1"])  # mkc's k1 is the k cell's k1


def test_normal_draws_are_three_sigma_and_bounded():
    z = seeds.standard_draws(5, np.arange(4000), "normal")
    assert scipy.stats.kstest(z[:, 0], scipy.stats.norm.cdf).pvalue > 1e-3
    f, bounded = seeds.variation_factors(z, "mkc", 99, "normal")
    raw = {name: 1 + 0.33 * z[:, j] for j, name in enumerate(seeds.VARIED)}
    outside = np.zeros(len(z), bool)
    for name in seeds.VARIED:
        lo, hi = seeds.FACTOR_BOUNDS
        assert np.all((f[name] >= lo) & (f[name] <= hi))
        outside |= (raw[name] < lo) | (raw[name] > hi)
        inside = (raw[name] >= lo) & (raw[name] <= hi)
        np.testing.assert_allclose(f[name][inside], raw[name][inside], rtol=1e-12)
    np.testing.assert_array_equal(bounded, outside)
    # P(|1 + 0.33 z| outside [0.05, 1.95]) = 2 P(z > 0.95 / 0.33) per field.
    p = 1 - (1 - 2 * scipy.stats.norm.sf(0.95 / 0.33)) ** 3
    assert abs(bounded.mean() - p) < 5 * np.sqrt(p * (1 - p) / len(z))


def test_variation_rejects_bad_input():
    draws = np.zeros((2, 3))
    with pytest.raises(ValueError, match="param"):
        seeds.variation_factors(draws, "x", 10, "uniform")
    with pytest.raises(ValueError, match=r"\[0, 100\)"):
        seeds.variation_factors(draws, "m", 100, "uniform")
    with pytest.raises(ValueError, match="distribution"):
        seeds.variation_factors(draws, "m", 10, "beta")


def test_vehicles_keep_the_unvaried_fields_nominal():
    car, bounded = seeds.vehicles(vehicle.PAPER_CAR, 2024, np.arange(20), "mkc", 60, "uniform")
    assert car.n_samples == 20 and not bounded.any()
    np.testing.assert_array_equal(car.m2, vehicle.PAPER_CAR.m2)
    np.testing.assert_array_equal(car.k2, vehicle.PAPER_CAR.k2)
    for name in ("m1", "k1", "c1"):
        ratio = np.asarray(getattr(car, name)) / getattr(vehicle.PAPER_CAR, name)
        assert np.all((ratio >= 0.4) & (ratio <= 1.6)) and ratio.std() > 0.1


def test_digest_is_stable_and_sensitive():
    a = settings.digest("roads", {"x": 1.0, "y": [1, 2]})
    assert a == settings.digest("roads", {"y": [1, 2], "x": 1.0})
    assert a != settings.digest("roads", {"x": 1.5, "y": [1, 2]})


def _roads_and_estimates(n=6, speed=15.0, dt=1e-3):
    """Class C roads on the time grid and estimates that differ from them in and out of band;
    the last estimate is all zeros (what a flagged sample holds)."""
    from roadest import iso8608

    rng = np.random.default_rng(7)
    dx = 0.05
    prof = iso8608.taper(iso8608.profile("C", 80.0, dx, rng, n_profiles=n), dx, 5.0)
    true = vehicle.road_to_time(prof, dx, speed, dt)
    t = np.arange(true.shape[1]) * dt
    est = (
        1.1 * true
        + 2e-3 * np.sin(2 * np.pi * 0.3 * speed * t)
        + 1e-3 * rng.standard_normal(true.shape)
    )
    est[-1] = 0.0
    return true, est, speed, dt


def test_sample_errors_match_the_metric_functions_applied_directly():
    """The errors computed from the truth summary equal metrics.all_metrics, iri.iri and
    iso8608.fit_gd_n0 / classify applied to both roads on the central window."""
    from roadest import iri, iso8608, metrics, truth

    true, est, speed, dt = _roads_and_estimates()
    band, margin = (0.05, 1.0), 10.0
    summary = truth.summary(true, dt, speed, band, margin)
    with np.errstate(divide="ignore", invalid="ignore"):
        got = metrics.sample_errors(true, est, dt, speed, band, margin, summary)
        want = metrics.all_metrics(true, est, dt, speed, band, margin)
    k = int(round(margin / (speed * dt)))
    w = slice(k, true.shape[1] - k)
    dx = speed * dt
    for name in metrics.NAMES:
        np.testing.assert_allclose(got[name], want[name], rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(summary["iri_true"], iri.iri(true[:, w], dx), rtol=1e-12)
    np.testing.assert_allclose(got["iri_est"], iri.iri(est[:, w], dx), rtol=1e-12)
    gd_true = iso8608.fit_gd_n0(true[:, w], dx, band)
    np.testing.assert_allclose(summary["gd_true"], gd_true, rtol=1e-12)
    assert list(summary["class_true"]) == list(iso8608.classify(gd_true))
    gd_est = iso8608.fit_gd_n0(est[:-1, w], dx, band)
    assert list(got["class_est"][:-1]) == list(iso8608.classify(gd_est))
    assert got["class_est"][-1] == ""  # the all-zero estimate has no class
    assert not got["class_hit"][-1]
    np.testing.assert_array_equal(
        got["class_hit"][:-1], iso8608.classify(gd_est) == iso8608.classify(gd_true[:-1])
    )
    iri_true = iri.iri(true[:, w], dx)
    np.testing.assert_allclose(
        got["iri_error"], 100 * (iri.iri(est[:, w], dx) - iri_true) / iri_true, rtol=1e-12
    )


def test_central_window_drops_the_margin_and_rejects_too_short_runs():
    w = metrics.central_window(1001, 1e-3, 10.0, 2.0)  # 2 m at 1 cm per step: 200 steps
    assert (w.start, w.stop) == (200, 801)
    with pytest.raises(ValueError, match="margin_m"):
        metrics.central_window(100, 1e-3, 10.0, 0.5)


# ---- each stage's settings and digest, and the library sources of each stage -------------


CODE = "0123456789abcdef"
"""A code digest, as the workflow gives the estimates' settings."""


def _tiny(**changes):
    from roadest import config

    raw = yaml.safe_load((ROOT / "tests/config/tiny.yaml").read_text())
    raw.update(changes)
    return config.validate(raw)


def test_stage_settings_chain_their_digests():
    """Each stage's digest covers its own settings and its upstream's: a change re-runs the
    stage where it enters and everything downstream, and nothing upstream."""
    keys = ("C", "mkc", "60", "54", "9.5")
    base = _tiny()
    moved = _tiny(band_cycles_per_m=[0.05, 0.8])  # enters at truth (and errors)
    heavier = _tiny(nominal_car={"m1": 400, "m2": 59, "k1": 36540, "k2": 242000, "c1": 3300})

    def digests(cfg, scoring="scoring-digest"):
        return {
            "roads": settings.roads_settings(cfg, "C", "paper", 0)["hash"],
            "responses": settings.responses_settings(cfg, "C", "paper", *keys[1:4], 0)["hash"],
            "truth": settings.truth_settings(cfg, "C", "paper", "54", 0)["hash"],
            "noisy": settings.noisy_settings(cfg, "C", "paper", *keys[1:], 0)["hash"],
            "estimates": settings.estimates_settings(
                cfg, "C", "paper", *keys[1:], "wiener", 0, CODE
            )["hash"],
            "errors": settings.errors_settings(
                cfg, "C", "paper", *keys[1:], "wiener", 0, CODE, scoring
            )["hash"],
        }

    a, b, c = digests(base), digests(moved), digests(heavier)
    assert {k for k in a if a[k] != b[k]} == {"truth", "errors"}
    assert {k for k in a if a[k] != c[k]} == {"responses", "noisy", "estimates", "errors"}
    rescored = digests(base, scoring="another-scoring-digest")  # the metrics' code edited
    assert {k for k in a if a[k] != rescored[k]} == {"errors"}
    noisy = settings.noisy_settings(base, "C", "paper", *keys[1:], 0)
    up = settings.responses_settings(base, "C", "paper", *keys[1:4], 0)
    assert noisy["upstream_hash"] == up["hash"]
    assert noisy["sample_start"] == 0 and noisy["sample_stop"] == 2


def test_stage_settings_do_not_depend_on_key_order():
    car = {"m1": 372, "m2": 59, "k1": 36540, "k2": 242000, "c1": 3300}
    a = _tiny(nominal_car=car)
    b = _tiny(nominal_car=dict(reversed(list(car.items()))))
    keys = ("C", "paper", "mkc", "60", "54", "9.5", "wiener", 0, CODE)
    assert settings.estimates_settings(a, *keys) == settings.estimates_settings(b, *keys)
    assert json.dumps(settings.estimates_settings(a, *keys))  # plain JSON: lists, dicts


def test_import_statements_are_every_import_of_the_tree_and_kept_between_runs(
    tmp_path, monkeypatch
):
    """The import statements of every library file and adapter, against an independent walk
    of the whole syntax tree (``ast.walk``); saved, then loaded in place of a parse."""
    import ast

    files = sorted((ROOT / "scripts").rglob("*.py"))
    assert len(files) > 50
    for f in files:
        want = sorted(
            [-1, "", [a.name for a in n.names]]
            if isinstance(n, ast.Import)
            else [n.level, n.module or "", [a.name for a in n.names]]
            for n in ast.walk(ast.parse(f.read_bytes()))
            if isinstance(n, ast.Import | ast.ImportFrom)
        )
        assert sorted(sources.import_statements(f.read_bytes(), str(f))) == want, f
    saved = tmp_path / ".snakemake" / "imports.json"
    sources.save_parsed(saved)
    monkeypatch.setattr(sources, "_PARSED", {})
    assert sources.load_parsed(saved) >= len(files) - 5  # (identical files share a digest)

    def no_parse(*a, **k):
        raise AssertionError("parsed again")

    monkeypatch.setattr(sources.ast, "parse", no_parse)
    deferred = ROOT / "scripts" / "roadest" / "estimators" / "ica.py"  # deferred imports
    assert [0, "sklearn.decomposition", ["FastICA"]] in sources.import_statements(
        deferred.read_bytes()
    )
    with pytest.raises(AssertionError, match="parsed again"):
        sources.import_statements(b"import roadest.iri\n")  # a content never seen
    saved.write_text("{not json")
    assert sources.load_parsed(saved) == 0 and sources.load_parsed(tmp_path / "none") == 0


@pytest.mark.heavy
def test_stage_sources_follow_the_imports():
    """The files a stage runs, found from the sources' syntax trees, checked here against
    what Python itself imports: for every stage, the modules its adapter names
    (``from roadest... import ...``), imported in a fresh interpreter, load only declared files."""
    from roadest import estimators

    def estimates(*names):
        mods = tuple(estimators.get(n).module for n in names)
        return sources.stage_sources(str(ROOT), "estimates", mods)

    est = estimates("wiener")
    assert "scripts/roadest/estimators/wiener.py" in est
    assert "scripts/roadest/estimators/kalman.py" not in est
    assert "scripts/roadest/study/adapter.py" in est
    root = str(ROOT)
    scoring = {
        s for s in sources.STAGES if "scripts/roadest/metrics.py" in sources.stage_sources(root, s)
    }
    assert scoring == {"estimates", "tables", "figures", "results"}
    for e in estimators.NAMES:  # the estimators never score: their digests leave it out
        mods = (estimators.info(e).module,)
        assert "scripts/roadest/metrics.py" not in sources.part_sources(root, "estimating", mods)
    assert "scripts/roadest/metrics.py" in sources.part_sources(root, "scoring")
    config = {
        s for s in sources.STAGES if "scripts/roadest/config.py" in sources.stage_sources(root, s)
    }
    assert not config  # the settings passed as params carry its values
    half = sources.stage_sources(root, "responses", ("roadest.study.halfcars",))
    assert "scripts/roadest/halfcar.py" in half
    assert not any("halfcar" in f for f in sources.stage_sources(root, "responses"))
    ica = estimates("ica")
    assert "scripts/roadest/estimators/wiener.py" in ica  # ica's blind reference
    assert "scripts/roadest/report/figures.py" not in est
    for stage in sources.STAGES:
        adapter = (ROOT / "scripts" / f"make_{stage}.py").read_text()
        lines = re.findall(r"^from roadest[\w.]* import [\w, ]+", adapter, re.M)
        code = (
            f"import sys, json; {'; '.join(lines)};"
            "print(json.dumps([getattr(m, '__file__', None) for n, m in sys.modules.items()"
            " if n.split('.')[0] == 'roadest']))"
        )
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        )
        imported = {str(Path(f).resolve().relative_to(ROOT)) for f in json.loads(out.stdout) if f}
        if stage == "estimates":  # the registry loads every estimator; the job runs them all
            declared = set(estimates(*estimators.NAMES))
        else:
            declared = set(sources.stage_sources(str(ROOT), stage))
        assert imported <= declared, (stage, imported - declared)
    with pytest.raises(ValueError, match="stage must be one of"):
        sources.stage_sources(str(ROOT), "nowhere")


def test_conditions_share_the_stages_they_do_not_change():
    """A condition changes the artifacts of the stages that depend on what it changes (the
    road: all; the car: responses on; the recorder: truth's grid and the observations on),
    and shares the paper's others; its settings carry its spec, a measured profile's digest."""
    cfg = _tiny()
    share = {
        (cond, stage): settings.stage_condition(cfg, cond, stage)
        for cond in ("paper", "iso_w3", "damper_1to3", "logger_100hz")
        for stage in ("roads", "responses", "truth", "noisy")
    }
    assert share[("iso_w3", "roads")] == share[("iso_w3", "truth")] == "iso_w3"
    assert share[("damper_1to3", "roads")] == share[("damper_1to3", "truth")] == "paper"
    assert share[("damper_1to3", "responses")] == "damper_1to3"
    assert share[("logger_100hz", "responses")] == "paper"
    assert share[("logger_100hz", "truth")] == share[("logger_100hz", "noisy")] == "logger_100hz"
    assert {v for (c, _), v in share.items() if c == "paper"} == {"paper"}
    keys = ("C", "logger_100hz", "mkc", "60", "54", "9.5", 0)
    noisy = settings.noisy_settings(cfg, *keys)
    assert noisy["dt"] == 0.01 and noisy["dt_simulation"] == 0.001
    assert noisy["condition_spec"] == {"recorder": {"rate_hz": 100}}
    assert settings.truth_settings(cfg, "C", "logger_100hz", "54", 0)["dt"] == 0.01
    assert not settings.observes_responses(cfg, "logger_100hz", "inf")  # recorded, not observed
    assert settings.observes_responses(cfg, "damper_1to3", "inf")
    car = settings.responses_settings(cfg, "C", "damper_1to3", "mkc", "60", "54", 0)
    assert car["condition_spec"] == {"car": {"damper_ratio": 3}}
    assert car["upstream_hash"] == settings.roads_settings(cfg, "C", "paper", 0)["hash"]
    prof = ROOT / "tests/config/profiles/short.csv"
    raw = yaml.safe_load((ROOT / "tests/config/tiny.yaml").read_text())
    realism = {**raw["studies"]["realism"], "conditions": ["paper", "m"]}
    realism.pop("extra_estimators", None)  # its conditions are not this overlay's
    measured = _tiny(  # a 30 m run: the file's length
        road_length_m=20,
        margin_m=5,
        conditions={"m": {"road": {"profile": str(prof)}}},
        studies={**raw["studies"], "realism": realism},
    )
    roads = settings.roads_settings(measured, "C", "m", 0)
    assert len(roads["condition_spec"]["road"]["profile_sha256"]) == 16
