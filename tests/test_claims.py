"""The README's numbers, each pinned by a test on a smaller run of the same code.

Where a README number comes from the full study (500 samples per cell), the test draws the
*first* samples of the same cell with the workflow's own seeds and library calls
(:func:`study_samples`: :func:`roadest.pipeline.simulate`, what the roads, responses, truth
and noisy stages store), so those samples are the study's own: their mean must be within a few standard
errors (the spread measured on these samples) of the README's mean, and their max cannot
exceed the README's max. Where a number comes from a docs script, the test runs that script's
function on fewer samples. Each test names the README sentence it pins.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from conftest import experiment
from roadest import (
    conditions,
    config,
    design,
    estimators,
    iso8608,
    metrics,
    noise,
    pipeline,
    recorder,
)
from roadest.estimators import wiener

CFG = config.load([])


def study_samples(cond: str, samples, cfg=CFG):
    """The samples ``samples`` (indices, or a count: the first ones) of a study's realism cell
    under condition ``cond`` (class C, m1, k1, c1 +-60 %, 54 km/h, 9.5 dB), as the workflow's
    artifacts hold them (:func:`roadest.pipeline.simulate`): what its noisy stage records, the
    true road at the recorded instants, the true cars, the recording's step, the speed and
    the clean signals as the condition's logger records them."""
    samples = np.arange(samples) if np.ndim(samples) == 0 else np.asarray(samples)
    sim = pipeline.simulate(cfg, design.Cell("C", "mkc", 60.0, 54.0, 9.5, cond), samples)
    rec_spec = conditions.spec_of(cfg.conditions, cond).get("recorder", {})
    clean, _ = conditions.record(
        {k: v.astype(float) for k, v in sim.responses.items()}, cfg.dt, rec_spec
    )
    obs = {k: v.astype(float) for k, v in sim.observed.items()}
    return obs, sim.true_road.astype(float), sim.car, sim.dt, sim.speed, clean


# ---------------------------------------------------------------------------- the README

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()
CONDITIONS = (
    "paper", "iso_w1.5", "iso_w2.5", "iso_w3", "events", "tyre_damping", "damper_1to3",
    "logger_100hz",
)  # fmt: skip
"""Table 9's columns in the README's order."""


def readme_row(header_word: str, estimator: str) -> list[tuple[float, float]]:
    """The ``mean / max`` cells of ``estimator``'s row in the README table whose header line
    holds ``header_word`` (the first two decimal numbers of each cell)."""
    lines = README.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("|") and header_word in ln)
    for ln in lines[start + 2 :]:
        if not ln.startswith("|"):
            break
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if cells[0].removesuffix(" (oracle)") == estimator:
            return [tuple(float(v) for v in re.findall(r"\d+\.\d+", c)[:2]) for c in cells[1:]]
    raise AssertionError(f"no row {estimator!r} in the README table with {header_word!r}")


def table9(name: str) -> dict[str, tuple[float, float]]:
    return dict(zip(CONDITIONS, readme_row("100 Hz logger", name)))


N_PIN = 40
"""Samples each Table 9 mean is pinned on (the first ones of the study's cell)."""
WORST = {
    "paper": 315, "iso_w1.5": 315, "iso_w2.5": 315, "iso_w3": 460, "events": 261,
    "tyre_damping": 283, "damper_1to3": 441, "logger_100hz": 481,
}  # fmt: skip
"""The sample holding adaptive's max in each cell of Table 9, found by running all 500
samples of the cell (the maxima then came out 8.24, 10.09, 6.41, 6.35, 14.14, 9.04, 14.08 and
24.88 %, means 4.02, 4.65, 3.41, 2.99, 5.32, 4.88, 5.22 and 11.34 %: the README's row)."""


def _scored(name, obs, true, dt, speed):
    est = estimators.get(name)
    road, info = estimators.estimate_with_info(
        name, {s: x for s, x in obs.items() if s in est.uses}, dt, speed, CFG.nominal_car,
        true if est.oracle else None,
    )  # fmt: skip
    err = metrics.relative_error(true, road, dt, speed, margin_m=CFG.margin_m)
    return err, info["flag"]


def _assert_mean_pinned(err, readme_mean, what):
    """The mean of a subset of the study's samples is within 3 standard errors (this
    subset's spread) and the README's rounding of the README's mean of all of them."""
    se = err.std(ddof=1) / np.sqrt(err.size)
    assert abs(err.mean() - readme_mean) <= 3 * se + 0.05, (what, err.mean(), readme_mean, se)


@pytest.mark.parametrize("cond", CONDITIONS)
def test_table9_adaptive_row(cond):
    """Pins README Table 9's ``adaptive`` row ("Beyond the paper's world"): the mean on the
    cell's first 40 samples (measured 3.83, 4.46, 3.29, 2.93, 5.14, 4.64, 5.32, 10.80 %, within
    1.5 standard errors of the row), the max on the sample that holds it (to the rounding:
    the float32 storage of the study moves errors by < 1e-5 point)."""
    readme_mean, readme_max = table9("adaptive")[cond]
    obs, true, _, dt, speed, _ = study_samples(cond, N_PIN)
    err, flag = _scored("adaptive", obs, true, dt, speed)
    _assert_mean_pinned(err[~flag], readme_mean, cond)
    assert err[~flag].max() <= readme_max + 0.05  # a subset of the samples of the max
    obs, true, _, dt, speed, _ = study_samples(cond, [WORST[cond]])
    worst, flag = _scored("adaptive", obs, true, dt, speed)
    assert not flag[0] and worst[0] == pytest.approx(readme_max, abs=0.06)


@pytest.mark.parametrize("cond", ["paper", "logger_100hz"])
def test_table9_model_inversions_and_icas(cond):
    """Pins README Table 9's wiener, kalman, ica and ica_oracle means on the paper's and the
    100 Hz logger's cells (first 40 samples; ICA's flagged samples left out, as the table
    does; the ICAs on the first 20), and so the README's "the ICAs near 100 %" on road data,
    not a sinusoid: measured wiener 46.8 and 50.4, kalman the same, ica and ica_oracle near
    105 and 98 %."""
    obs, true, _, dt, speed, _ = study_samples(cond, N_PIN)
    for name in ("wiener", "kalman", "ica", "ica_oracle"):
        rows = slice(None) if name in ("wiener", "kalman") else slice(20)  # FastICA's cost
        sub = {k: v[rows] for k, v in obs.items()}
        err, flag = _scored(name, sub, true[rows], dt, speed)
        _assert_mean_pinned(err[~flag], table9(name)[cond][0], (cond, name))
        assert err[~flag].max() <= table9(name)[cond][1] + 0.05, (cond, name)
    assert 90.0 < err[~flag].mean() < 100.0  # the oracle's ICA: about 98 % (README summary)


# ----------------------------------------------------------- the oracle bounds of Table 9


def _oracle(cond, samples):
    """ORACLE: roadest.estimators.wiener.oracle_bound given the samples' true car, class C's
    true spectrum, the true noise PSDs, the logger's filter and the damper's true force."""
    obs, true, car, dt, speed, rec = study_samples(cond, samples)
    N = {k: 2 * dt * noise.noise_std(v, 9.5) ** 2 for k, v in rec.items()}
    spec = conditions.spec_of(CFG.conditions, cond)
    gain = force = None
    if "rate_hz" in spec.get("recorder", {}):
        rate = float(spec["recorder"]["rate_hz"])
        gain = lambda f: recorder.antialias_response(f, CFG.dt, rate)  # noqa: E731
    if "damper_ratio" in spec.get("car", {}):
        r = float(spec["car"]["damper_ratio"])
        rate_d = np.abs(np.gradient(rec["deflection"], dt, axis=-1))
        force = (car.c1 * (r - 1) / (r + 1) / car.m1)[:, None] * rate_d
    bound = wiener.oracle_bound(obs, dt, speed, car, iso8608.GD_N0["C"], N, gain=gain, force=force)
    return metrics.relative_error(true, bound, dt, speed, margin_m=CFG.margin_m), obs, true, dt


def test_logger_oracle_bound_and_adaptive_near_it():
    """Pins the README's "the multichannel Wiener filter given the true car, the road's
    spectrum and the noise (an oracle, `wiener.oracle_bound`) gets 10.8 / 24.3 % on these very
    samples" and "adaptive within 1.5 points of it": the oracle (measured 10.76 / 24.25 % on
    all 500 samples, sample 88 the worst) on the first 40 samples (10.32 % mean), and adaptive
    0.48 point above it on them (0.58 on all 500; the paired spread gives a standard error of
    0.08)."""
    err, obs, true, dt = _oracle("logger_100hz", N_PIN)
    _assert_mean_pinned(err, 10.8, "oracle bound")
    # the realism target (mean <= 6 %, docs/adaptive.md) is out of reach of any estimator
    assert err.mean() > 6.0
    est, flag = _scored("adaptive", obs, true, dt, 15.0)
    gap = est - err
    assert not flag.any()
    assert 0.0 < gap.mean() < 1.5, gap.mean()
    worst, _, _, _ = _oracle("logger_100hz", [88])
    assert worst[0] == pytest.approx(24.3, abs=0.3)  # measured 24.25


def test_damper_oracle_bound_reaches_the_worst_sample():
    """Pins the README's "with the damper, so does an oracle, the multichannel Wiener filter
    given the true car, the road's spectrum, the noise and the damper's true force,
    `wiener.oracle_bound`: 13.8 %": on the damper 1:3 cell's worst sample (441, adaptive's
    14.08 %), the oracle with the damper's true force removed gets 13.79 % (its max over all
    500 samples)."""
    err, obs, true, dt = _oracle("damper_1to3", [WORST["damper_1to3"]])
    assert err[0] == pytest.approx(13.8, abs=0.3)  # measured 13.79
    est, _ = _scored("adaptive", obs, true, dt, 15.0)
    assert est[0] > 12.0 and abs(est[0] - err[0]) < 1.0  # the estimator is at the bound


# ---------------------------------------------------------- "What works" (experiments/what_works.py)


def test_what_works_table():
    """Pins the README's "What works" table (class C, 15 m/s, 9.5 dB, +-p % on m1, k1, c1;
    100 samples, ``experiments/what_works.py``): the same script's ``run`` on 6 samples of its own
    (another draw: the script draws all samples at once), each mean within 3 standard
    errors of the difference of two independent means (this run's spread; measured on 12
    samples, e.g. wiener 5.6, 18.2, 35.8, 58.5, adaptive 3.6, 3.6, 3.9, 4.1, ica 98.0 to 108.5,
    ica_oracle about 97 %)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
    import what_works

    names = ("wiener", "kalman", "ica", "ica_oracle", "adaptive")
    n = 6
    results = what_works.run(list(names), n, seed=7)
    for name in names:
        row = dict(zip(what_works.VARIATIONS, readme_row("| 60 % |", name)))
        for p, (readme_mean, _) in row.items():
            err = results[name]["error"][p]
            se = err.std(ddof=1) * np.sqrt(1 / n + 1 / 100)
            assert abs(err.mean() - readme_mean) <= 3 * se + 0.05, (name, p, err.mean())


# ---------------------------------------------------------------- "How far to trust it"


def test_how_far_to_trust_it_with_a_car_that_is_off():
    """Pins the README's "How far to trust it" row "1 kHz, a1, a2, deflection" with the car
    off (m1 40 % heavier, k1 40 % softer, c1 40 % stiffer than the nominal the command is
    given), made by ``experiments/how_far.py`` on four roads: the same script's functions on
    the first two of them, each mean within 3 standard errors (these segments' spread) of
    the README's (measured here: wiener 18.2, adaptive 3.0 %)."""
    how_far = experiment("how_far")
    rate, sensors = how_far.RECORDINGS["1 kHz, a1, a2, deflection"]
    row = dict(
        zip(
            ("default", "wiener", "wiener_off", "adaptive_off"),
            readme_row("car off |", "1 kHz, a1, a2, deflection"),
        )
    )
    for name, readme in (("wiener", row["wiener_off"][0]), ("adaptive", row["adaptive_off"][0])):
        e = np.concatenate(
            [
                how_far.segment_errors(
                    *how_far.recording_of(seed, how_far.OFF, rate, sensors), name
                )[0]
                for seed in (1, 2)
            ]
        )
        print(name, np.round(e, 2))
        _assert_mean_pinned(e, readme, name)


def test_how_far_adaptive_finds_a_car_that_is_off_from_a1_alone():
    """Pins the README's "How far to trust it" row "1 kHz, a1" for ``adaptive`` with the car
    off: on roads 2 and 3 of the four its search, through the command's own confinement
    (``a1`` confined below the road's band only), ends on no bound, finds m1, k1 and c1
    (measured within 5, 2 and 9 % of the truth) and an IRI per 100 m within 4.0 and 0.7 %
    mean, where ``wiener`` with the nominal car is 18 % off."""
    how_far = experiment("how_far")
    from roadest import drive, recording, vehicle

    rate, sensors = how_far.RECORDINGS["1 kHz, a1"]
    true = np.array([how_far.OFF.m1, how_far.OFF.k1, how_far.OFF.c1])
    for seed in (1, 2):
        df, profile = how_far.recording_of(seed, how_far.OFF, rate, sensors)
        rec = recording.condition(df, speed=how_far.SPEED)
        options = drive.confined_options("adaptive", rec.sensors)
        assert options == {"signal_top": False}
        report = drive.drive_report(rec, "adaptive", vehicle.PAPER_CAR, **options)
        (e,) = report.estimates
        assert not e.info["at_bound"], e.info["bound"]
        found = np.array([e.info["m1"], e.info["k1"], e.info["c1"]])
        assert np.all(np.abs(found / true - 1) < 0.15), found / true
        err = how_far.segment_errors(df, profile, "adaptive")[0]
        assert err.mean() < 8.0, err  # measured 4.0 and 0.7 %; wiener 18 %


# ---------------------------------------------------------------- "A worked example"


def test_the_worked_example_prints_what_the_readme_shows(tmp_path, monkeypatch, capsys):
    """The README's first worked example, its two commands read from the README
    (``roadest simulate ... --seed 42``, then ``roadest estimate recording.csv --speed 15
    ...``) and run as written: the true road's Gd(n0)
    and IRI, the identified m1 and the estimate's Gd(n0), IRI and per-segment IRI, as the
    README quotes them (to their printed digits)."""
    from roadest import cli

    block = README.split("### A worked example", 1)[1].split("**A drive at a varying speed", 1)[0]
    commands = [
        shlex.split(line.removeprefix("$ .venv/bin/roadest "))
        for line in block.splitlines()
        if line.startswith("$ .venv/bin/roadest ")
    ]
    simulate, estimate = commands[:2]
    assert simulate[0] == "simulate" and estimate[0] == "estimate"
    monkeypatch.chdir(tmp_path)
    assert cli.main(simulate) == 0
    truth = re.search(r"Gd\(n0\) = ([\d.]+)e-6 m\^3, class C, IRI = ([\d.]+) m/km", block)
    out = capsys.readouterr()
    assert truth and truth.group(0) in out.out + out.err
    assert cli.main(estimate) == 0
    out = capsys.readouterr()
    text = out.out + out.err
    for pattern in (
        r"identified m1 = [\d.]+ kg",
        r"fitted Gd\(n0\)   = [\d.]+e-6 m\^3",
        r"IRI             = [\d.]+ m/km",
        r" +20\.0 - +120\.0 +[\d.]+ +C +[\d.]+",
        r" +220\.0 - +319\.9 +[\d.]+ +C +[\d.]+",
    ):
        quoted = re.search(pattern, block)
        assert quoted, pattern
        assert quoted.group(0) in text, (quoted.group(0), text)


@pytest.mark.heavy
@pytest.mark.parametrize(("cond", "readme_col"), [("phone_dashboard", 8), ("phone_floor", 9)])
def test_table9_calibrated_row(cond, readme_col):
    """Pins README Table 9's ``calibrated`` row on the half-car conditions: the mean band
    error of the cell's first 12 samples, each calibrated on its own reference drives (the
    study's: :func:`roadest.pipeline.simulation.references`), within 3 standard errors of
    the README's mean of all 500 (measured here 14.1 and 21.7 %, standard errors 1.4 and 5.2)."""
    from roadest import settings
    from roadest.pipeline import jobs, simulation

    readme_mean, _ = readme_row("phone on a dashboard holder", "calibrated")[readme_col]
    n = 12
    obs, true, _, dt, speed, _ = study_samples(cond, n)
    rjob = jobs.ResponsesJob.of(settings.responses_settings(CFG, "C", cond, "mkc", 60, 54, 0))
    noisy = settings.noisy_settings(CFG, "C", cond, "mkc", 60, 54, 9.5, 0)
    ref = simulation.references(rjob, dict(jobs.NoisyJob.of(noisy).recorder), 9.5, np.arange(n))
    road = estimators.estimate(
        "calibrated", {"a1": obs["a1"]}, dt, speed, CFG.nominal_car, reference=ref
    )
    err = metrics.relative_error(true, road, dt, speed, margin_m=CFG.margin_m)
    print(cond, np.round(err, 1))
    _assert_mean_pinned(err, readme_mean, f"calibrated {cond}")
