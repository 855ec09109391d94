"""The study's calibration drives: each sample's own true car over its own reference road
(:mod:`roadest.study.reference_drives`), for the estimators that take them (``Estimator.reference``).
Loaded only by the estimates of those estimators."""

from __future__ import annotations

import numpy as np

from . import conditions, halfcars, reference_drives
from .jobs import ResponsesJob
from .simulation import true_cars


def references(job: ResponsesJob, recorder, snr_db: float, samples) -> dict[str, np.ndarray]:
    """The calibration drives of some samples (:mod:`roadest.study.reference_drives`): each sample's own
    true car (as :func:`roadest.study.simulation.true_cars`, or
    :func:`roadest.study.halfcars.sample_half_cars`) over its own reference road at
    the cell's speed times :data:`roadest.study.reference_drives.SPEED_FACTORS`, recorded by the
    condition's logger (``recorder``) with noise at ``snr_db``, as the option ``reference``
    of an estimator that takes it (:mod:`roadest.estimators.calibrated`: the arrays it reads).
    The half-car fields handed on (``half_<field>``) are the condition's NOMINAL half-car, the
    calibration's starting point and what it holds (masses, tyres, wheelbase): never the
    sample's true car, which only drives the reference road.
    """
    samples = np.asarray(samples, np.int64)
    half = conditions.is_half_car(job.car)
    cars = halfcars.sample_half_cars(job, samples) if half else true_cars(job, samples)[0]
    nominal = halfcars.half_car(job.car) if half else None  # what the surveyor assumes
    roads = [reference_drives.road(job.seed, int(i), job.dx_m) for i in samples]
    got = reference_drives.drives_many(cars, roads, job.dx_m, job.speed, job.dt, dict(recorder), snr_db, job.seed, samples)  # fmt: skip
    rows = [(road, g, nominal) for road, g in zip(roads, got)]
    out = {"road": np.array([r[0] for r in rows]), "dx": np.full(len(rows), job.dx_m)}
    for k in range(len(rows[0][1])):
        width = max(r[1][k][0].size for r in rows)
        a = np.full((len(rows), width), np.nan)
        for j, r in enumerate(rows):
            a[j, : r[1][k][0].size] = r[1][k][0]
        out |= {f"a1_{k}": a, f"dt_{k}": np.array([r[1][k][1] for r in rows])}
        out[f"speed_{k}"] = np.array([r[1][k][2] for r in rows])
    out["half_model"] = np.full(len(rows), float(half))
    for f in halfcars.FIELDS:
        v = [np.nan if r[2] is None or getattr(r[2], f) is None else getattr(r[2], f) for r in rows]
        out[f"half_{f}"] = np.array(v, float)
    return out
