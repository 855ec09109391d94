"""What the tiny run (tests/config/tiny.yaml, the ``tiny_run`` fixture of conftest.py) writes,
looked at inside its artifacts: the realism conditions are checked in the data, not as
settings, and the estimates stage's seam (what it hands the estimators, what it stores).

References are independent of the workflow: scipy.signal's Welch PSD and Butterworth filter,
numpy's least squares on the equations of motion, the events' closed-form shapes, and the
estimators run again here on the stored recordings.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from roadest import artifact_files, estimators, vehicle
from roadest.study import conditions

pytestmark = pytest.mark.slow
CELL = "param~mkc/var~60/speed~54"


def art(wd, stage, cond, rest=""):
    """The artifact of ``stage`` for the realism cell (class C) under ``cond``, shard 0."""
    parts = {
        "roads": f"road~C/cond~{cond}",
        "truth": f"road~C/cond~{cond}/speed~54",
        "responses": f"road~C/cond~{cond}/{CELL}",
        "noisy": f"road~C/cond~{cond}/{CELL}/snr~9.5",
        "estimates": f"road~C/cond~{cond}/{CELL}/snr~9.5",
    }[stage]
    return artifact_files.read_artifact(
        str(wd / "results/data" / stage / parts / rest / "shard~0.parquet")
    )


def test_estimates_store_the_diagnostics_of_adaptive_and_kalman(tiny_run):
    """adaptive and kalman run in every cell, and their per-sample diagnostics are stored as
    ``info_*`` columns (the identified car, the fitted road level)."""
    wd, _ = tiny_run
    for path in (wd / "results/data/estimates").rglob("estimator~adaptive/*.parquet"):
        cols = artifact_files.read_artifact(str(path)).columns()
        for k in ("m1", "k1", "c1", "gd_n0", "waviness", "damper_ratio", "prior", "events"):
            assert np.all(np.isfinite(cols[f"info_{k}"])), (path, k)
    kalman = list((wd / "results/data/estimates").rglob("estimator~kalman/*.parquet"))
    assert kalman
    for path in kalman:
        cols = artifact_files.read_artifact(str(path)).columns()
        assert np.all(cols["info_gd_n0"] > 0) and np.all(cols["info_noise_std"] >= 0)


@pytest.mark.parametrize("cond", ["paper", "logger_100hz"])
def test_adaptive_was_given_a2_and_the_deflection(tiny_run, cond):
    """The stored identification is adaptive's on the stored a1, a2 and deflection together
    (run again here on the noisy artifact), not on a1 alone: the estimates job loaded the
    optional sensors from the noisy artifacts (the 100 Hz logger's too)."""
    wd, _ = tiny_run
    noisy = art(wd, "noisy", cond)
    dt, speed = float(noisy.meta["dt"]), float(noisy.meta["speed_kmh"]) / 3.6
    obs = {k: noisy.series(k, np.float32).astype(float) for k in ("a1", "a2", "deflection")}
    estimates = art(wd, "estimates", cond, "estimator~adaptive")
    stored = estimates.columns()
    car = vehicle.QuarterCar(**estimates.meta["nominal_car"])
    _, all3 = estimators.estimate_with_info("adaptive", obs, dt, speed, car)
    _, a1 = estimators.estimate_with_info("adaptive", {"a1": obs["a1"]}, dt, speed, car)
    np.testing.assert_allclose(stored["info_m1"], all3["m1"], rtol=1e-9)
    assert not np.allclose(stored["info_m1"], a1["m1"], rtol=1e-3)


def _welch(x, dx):
    return scipy.signal.welch(x, fs=1.0 / dx, nperseg=512, axis=-1)


def test_the_w3_road_has_the_slope_minus_3(tiny_run):
    """The iso_w3 condition's stored roads: Welch PSD log-log slope over 0.1 to 2 cycles/m
    near -3; and against the paper's roads of the same samples (common random numbers: the
    same phases), the PSD ratio falls as n^-1, the difference of the slopes."""
    wd, _ = tiny_run
    w3, w2 = art(wd, "roads", "iso_w3"), art(wd, "roads", "paper")
    dx = float(w3.meta["dx_m"])
    n, p3 = _welch(w3.series("road"), dx)  # 50 m roads: segments of 25.6 m
    _, p2 = _welch(w2.series("road"), dx)
    band = (n >= 0.1) & (n <= 2.0)
    slope3 = np.polyfit(np.log(n[band]), np.log(p3.mean(0)[band]), 1)[0]
    ratio = np.polyfit(np.log(n[band]), np.log((p3 / p2).mean(0)[band]), 1)[0]
    assert slope3 == pytest.approx(-3.0, abs=0.3)  # measured -2.91 (the paper's w = 2: -1.87)
    assert ratio == pytest.approx(-1.0, abs=0.1)  # measured -1.03


def test_the_events_are_at_their_places(tiny_run):
    """The events condition's stored roads minus the paper's (the same samples): the 3 cm
    pothole centred at 20 m and the 5 cm hump centred at 32 m of tests/config/tiny.yaml, at
    their depth and height (both wider than the 250 mm tyre envelope), and nothing elsewhere."""
    wd, _ = tiny_run
    ev, paper = art(wd, "roads", "events"), art(wd, "roads", "paper")
    dx = float(ev.meta["dx_m"])
    diff = ev.series("road") - paper.series("road")
    x = np.arange(diff.shape[-1]) * dx
    np.testing.assert_allclose(diff[:, np.argmin(np.abs(x - 20.0))], -0.03, atol=1e-4)
    np.testing.assert_allclose(diff[:, np.argmin(np.abs(x - 32.0))], 0.05, atol=2e-4)
    away = (np.abs(x - 20.0) > 0.6) & (np.abs(x - 32.0) > 2.1)
    assert np.abs(diff[:, away]).max() < 1e-6  # float32 storage


def test_the_damper_1to3_is_in_the_responses(tiny_run):
    """The damper condition's stored responses obey m1 a1 = -k1 d - c_c min(d', 0) - c_r
    max(d', 0) with c_r / c_c = 3 (numpy's least squares on the stored a1 and deflection, d'
    by central differences), the paper's with c_r / c_c = 1; the true k1 / m1 comes back."""
    wd, _ = tiny_run
    for cond, want in (("damper_1to3", 3.0), ("paper", 1.0)):
        resp = art(wd, "responses", cond)
        dt = float(resp.meta["dt"])
        a1, d = resp.series("a1"), resp.series("deflection")
        cols = resp.columns()
        w = np.gradient(d, dt, axis=-1)
        for i in range(a1.shape[0]):
            X = np.stack([d[i], np.minimum(w[i], 0.0), np.maximum(w[i], 0.0)], -1)[5:-5]
            k, cc, cr = np.linalg.lstsq(-X, a1[i, 5:-5], rcond=None)[0]
            # measured within 1.1e-4 (ratio) and 1.4e-4 (k1 / m1) of the truth: float32 storage
            assert cr / cc == pytest.approx(want, rel=5e-4), (cond, i)
            assert k == pytest.approx(cols["k1"][i] / cols["m1"][i], rel=5e-4)
    damped = art(wd, "responses", "damper_1to3").series("a1")
    assert not np.allclose(damped, art(wd, "responses", "paper").series("a1"))


def test_the_100_hz_logger_artifact(tiny_run):
    """The logger_100hz condition's noisy artifact has the step 0.01 s, its truth too, and it
    is the 1 kHz response (the stored paper responses: the logger does not change the car)
    through scipy's own 4th-order Butterworth at 40 Hz run forwards and backwards, sampled
    every 10th point, plus noise at 9.5 dB: the residual's variance is the noise's (measured
    0.99 to 1.16 of it; one variance of 290 points scatters by 0.08). And the filter is
    there: the residual does not contain the difference between sampling a2 without the
    filter and with it (its regression coefficient on it is 0 with the filter, 1 without:
    measured -0.07, standard error 0.14)."""
    wd, _ = tiny_run
    noisy, truth = art(wd, "noisy", "logger_100hz"), art(wd, "truth", "logger_100hz")
    resp = art(wd, "responses", "paper")
    assert float(noisy.meta["dt"]) == 0.01 and float(truth.meta["dt"]) == 0.01
    n = noisy.series("a2").shape[-1]
    assert truth.series("road").shape[-1] == n
    sos = scipy.signal.butter(4, 40.0, fs=1000.0, output="sos")
    mid = slice(20, n - 20)  # away from the filters' end effects
    for k in ("a1", "a2", "deflection"):
        fine = resp.series(k)
        filtered = scipy.signal.sosfiltfilt(sos, fine, axis=-1)[:, ::10][:, :n]
        sigma2 = np.mean(filtered**2, -1) / 10 ** (9.5 / 10)
        resid = (noisy.series(k) - filtered)[:, mid]
        np.testing.assert_allclose(resid.var(-1) / sigma2, 1.0, atol=0.3)
        if k == "a2":  # the sensor with response above the logger's band (the wheel hop)
            alias = (fine[:, ::10][:, :n] - filtered)[:, mid]
            assert abs(np.sum(resid * alias) / np.sum(alias**2)) < 0.5


@pytest.mark.parametrize("cond", ["paper", "events", "damper_1to3", "logger_100hz"])
def test_the_claims_tests_draw_the_studys_own_samples(tiny_run, cond):
    """tests/test_claims.py pins the README's numbers on samples it draws itself with
    ``study_samples``: on the tiny config, they are the tiny run's stored recordings and
    true roads (to float32 storage: measured 1e-6 of each signal's standard deviation)."""
    from test_claims import study_samples

    from roadest import config

    wd, _ = tiny_run
    cfg = config.load([str(wd / "tests/config/tiny.yaml")])
    obs, true, _, _, _, _ = study_samples(cond, 2, cfg)
    noisy = art(wd, "noisy", cond)
    for k, x in obs.items():
        assert np.abs(noisy.series(k) - x).max() < 1e-5 * x.std(), k
    shared = conditions.stage_condition(cfg.conditions, cond, "truth")
    np.testing.assert_allclose(art(wd, "truth", shared).series("road"), true, atol=1e-7)
