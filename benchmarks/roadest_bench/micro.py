"""In-process micro-benchmarks: each estimator's CPU per sample on the benchmark batch, and
``vehicle.simulate`` against per-sample ``scipy.signal.lsim``."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.signal

from .settings import BATCH_LENGTH, DT, DX, SNR_DB, SPEED, VARIATION


def _timed(func, *args, **kwargs):
    t0, c0 = time.perf_counter(), time.process_time()
    out = func(*args, **kwargs)
    return out, time.perf_counter() - t0, time.process_time() - c0


def median_time(func, repeats: int, *args, **kwargs) -> dict:
    """First-call wall time and the medians (wall and CPU, s) of ``repeats`` further calls."""
    _, first, _ = _timed(func, *args, **kwargs)
    runs = [_timed(func, *args, **kwargs)[1:] for _ in range(repeats)]
    return {
        "first_s": first,
        "wall_s": float(np.median([r[0] for r in runs])),
        "cpu_s": float(np.median([r[1] for r in runs])),
    }


def batch(n_samples: int, length: float, seed: int = 2024):
    """Class C roads of ``length`` m, the paper's car with m1, k1, c1 uniform +-60 %: the
    road on the time grid (m), the cars (one per sample) and the generator for the noise."""
    from roadest import iso8608, vehicle

    rng = np.random.default_rng(seed)
    prof = iso8608.taper(iso8608.profile("C", length, DX, rng, n_profiles=n_samples), DX, 5.0)
    road = vehicle.road_to_time(prof, DX, SPEED, DT)
    nominal = vehicle.PAPER_CAR
    u = rng.uniform(-1, 1, size=(3, n_samples))
    car = nominal.replace(
        m1=nominal.m1 * (1 + VARIATION * u[0]),
        k1=nominal.k1 * (1 + VARIATION * u[1]),
        c1=nominal.c1 * (1 + VARIATION * u[2]),
    )
    return road, car, rng


def bench_simulate(n_samples: int, repeats: int = 5) -> dict:
    """``vehicle.simulate`` on the whole batch (100 m roads) against per-sample
    ``scipy.signal.lsim``.

    Both are timed (wall) as the median of ``repeats`` runs after a first one (lsim on up to
    20 samples, scaled); the first call of simulate is reported too: it pays for the first
    touch of its output memory.
    """
    from roadest import vehicle

    road, car, _ = batch(n_samples, 100.0)
    sim = median_time(vehicle.simulate, repeats, car, road, DT)
    n_ref = min(n_samples, 20)
    t = np.arange(road.shape[1]) * DT
    systems = [vehicle.state_space(car.take(i)) for i in range(n_ref)]

    def lsim_route():
        for i, ss in enumerate(systems):
            scipy.signal.lsim(ss, road[i], t)

    t_lsim = median_time(lsim_route, repeats)["wall_s"] / n_ref * n_samples
    return {
        "samples": n_samples,
        "steps": road.shape[1],
        "simulate_s": sim["wall_s"],
        "simulate_first_s": sim["first_s"],
        "lsim_s": t_lsim,
        "lsim_timed_samples": n_ref,
        "repeats": repeats,
        "ratio": t_lsim / sim["wall_s"],
        "ratio_first": t_lsim / sim["first_s"],
    }


def _row(name: str, label: str, timing: dict, with_fits: bool, samples: int, steps: int):
    return {
        "estimator": name,
        "label": label,
        "with_fits": with_fits,
        "samples": samples,
        "steps": steps,
        "wall_s": timing["wall_s"],
        "cpu_s": timing["cpu_s"],
        "ms_per_sample": 1e3 * timing["cpu_s"] / samples,
        "wall_ms_per_sample": 1e3 * timing["wall_s"] / samples,
    }


def bench_estimators(n_samples: int, repeats: int = 2, names: Sequence[str] | None = None):
    """Each registered estimator (or those in ``names``) on the benchmark batch (class C,
    15 m/s, 140 m runs, dt 1 ms, 9.5 dB on a1, a2 and deflection, the paper's car +-60 % on
    m1, k1, c1): the median of ``repeats`` calls after a first one, wall and CPU; an
    estimator that reuses another's fits is also timed with them, as the workflow runs it.

    Returns
    -------
    list of dict
        ``estimator``, ``label``, ``with_fits``, ``samples``, ``steps``, ``wall_s``,
        ``cpu_s``, ``ms_per_sample`` (CPU) and ``wall_ms_per_sample``.
    """
    from roadest import estimators, noise, vehicle

    road, car, rng = batch(n_samples, BATCH_LENGTH)
    res = vehicle.simulate(car, road, DT)
    observed = {k: noise.add_noise(v, SNR_DB, rng) for k, v in res.sensors().items()}
    nominal = vehicle.PAPER_CAR
    size = (n_samples, road.shape[1])
    rows = []
    for name in estimators.NAMES if names is None else names:
        est = estimators.get(name)
        if est.reference:  # it needs the study's reference drives; the study times it
            continue
        args = (name, observed, DT, SPEED, nominal, road if est.oracle else None)
        timing = median_time(estimators.estimate_with_info, repeats, *args)
        rows.append(_row(name, name, timing, False, *size))
        if est.fit_from is not None:  # as the workflow runs it: with the other estimator's fits
            fit = estimators.estimate_with_info(est.fit_from, observed, DT, SPEED, nominal)[1]
            timing = median_time(estimators.estimate_with_info, repeats, *args, fit=fit)
            label = f"{name} with {est.fit_from}'s fits (as the workflow runs it)"
            rows.append(_row(name, label, timing, True, *size))
    return rows


def workflow_ms(est_rows: Sequence[Mapping]) -> dict[str, float]:
    """Estimator -> CPU ms per sample as the workflow runs it (with another estimator's fits
    where it reuses them)."""
    out = {}
    for r in est_rows:
        if r["with_fits"] or r["estimator"] not in out:
            out[r["estimator"]] = r["ms_per_sample"]
    return out
