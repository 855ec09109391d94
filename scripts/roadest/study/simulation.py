"""The study's simulation chain, stage by stage: roads, true vehicles and their clean
responses, the true road on the recorded grid, and what the logger records with sensor noise.

Each function takes a stage's typed job (:mod:`roadest.study.jobs`) and the previous
stage's values as the workflow stores them (float32), works in blocks of samples
(:func:`roadest.study.design.block_rows`, bounded memory; each sample is computed on its own, so
blocks give the numbers of one batch), and draws its random numbers from the study's one
scheme (:func:`roadest.study.seeds.sample_rng`).
"""

from __future__ import annotations

import numpy as np

from .. import noise, truth, vehicle
from . import conditions, seeds
from .design import block_rows
from .jobs import NoisyJob, ResponsesJob, RoadsJob, TruthJob


def roads(job: RoadsJob, samples=None) -> np.ndarray:
    """The spatial road profiles of some samples (default: the job's shard).

    Returns
    -------
    ndarray
        ``(samples, points)`` elevation, m, at ``x = j dx_m`` (float64; the workflow stores
        it as float32).
    """
    samples = job.samples.indices() if samples is None else np.asarray(samples, np.int64)
    spec = job.road
    measured = conditions.measured_profile(spec["profile"], job.dx_m) if "profile" in spec else None
    key = seeds.road_key(job.road_class)
    rows = []
    for i in samples:
        rng = seeds.sample_rng(job.seed, "roads", key, int(i))
        events_rng = (
            seeds.sample_rng(job.seed, "events", key, int(i)) if spec.get("event_rates") else None
        )
        rows.append(
            conditions.road(
                spec, job.road_class, job.length_m, job.dx_m, rng, method=job.method,
                taper_m=job.taper_m, measured=measured, band=job.band, events_rng=events_rng,
            )
        )  # fmt: skip
    return np.array(rows)


def run_steps(points: int, dx: float, speed: float, dt: float) -> int:
    """Time steps of a run over a profile of ``points`` at ``dx`` m, at ``speed`` m/s and
    step ``dt`` s (what sizes the blocks)."""
    return int(points * dx / (speed * dt)) + 1


def true_cars(job: ResponsesJob, samples) -> tuple[vehicle.QuarterCar, np.ndarray]:
    """The true vehicles of some samples (the nominal car varied by the cell's draws, with
    the condition's car part), and which draws were clipped."""
    car, bounded = seeds.vehicles(
        job.nominal_car, job.seed, samples, job.param, job.var_pct, job.distribution
    )
    return conditions.true_car(car, job.car), bounded


def responses(
    job: ResponsesJob, car: vehicle.QuarterCar, profiles, samples=None
) -> dict[str, np.ndarray]:
    """The clean responses of the true vehicles ``car`` over the stored ``profiles``; for a
    condition of another vehicle model, its module's responses of ``samples``
    (:func:`roadest.study.conditions.model`: the half-car's phone as ``a1``).

    Returns
    -------
    dict
        Sensor of ``job.sensors`` -> ``(samples, steps)`` float32 (m/s^2, or m).
    """
    n = profiles.shape[0]
    model = conditions.model(job.car)
    if model is not None:
        return model.responses(job, profiles, samples)
    series = {}
    block = block_rows(run_steps(profiles.shape[-1], job.dx_m, job.speed, job.dt))
    for i in range(0, n, block):
        rows = slice(i, min(i + block, n))
        road_t = vehicle.road_to_time(
            np.asarray(profiles[rows], np.float64), job.dx_m, job.speed, job.dt
        )
        sensors = vehicle.simulate(car.take(rows), road_t, job.dt).sensors()
        for k in job.sensors:
            series.setdefault(k, np.empty((n, road_t.shape[-1]), np.float32))[rows] = sensors[k]
    return series


def true_roads(job: TruthJob, profiles) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The road under the tyre exactly as the responses simulate it, at the instants the
    condition's logger records, and what scoring needs of it (:func:`roadest.truth.summary`:
    IRI, Gd(n0), class, computed before the float32 storage).

    Returns
    -------
    road : ndarray
        ``(samples, steps)`` float32, m.
    summary : dict
        ``iri_true`` (m/km), ``gd_true`` (m^3), ``class_true``, one per sample.
    """
    n = profiles.shape[0]
    block = block_rows(run_steps(profiles.shape[-1], job.dx_m, job.speed, job.dt))
    road_t, parts = None, []
    for i in range(0, n, block):
        rows = slice(i, min(i + block, n))
        part = conditions.recorded_road(
            np.asarray(profiles[rows], np.float64), job.dx_m, job.speed, job.dt_simulation, job.dt
        )
        if road_t is None:
            road_t = np.empty((n, part.shape[-1]), np.float32)
        road_t[rows] = part
        parts.append(truth.summary(part, job.dt, job.speed, job.band, job.margin_m))
    return road_t, {k: np.concatenate([q[k] for q in parts]) for k in parts[0]}


def recorded(job: NoisyJob, clean: dict[str, np.ndarray], samples) -> dict[str, np.ndarray]:
    """What the condition's logger records of the stored clean responses (the ideal
    recorder: the stored values), with white noise at the cell's SNR drawn per sample and
    sensor (the same in every condition: common random numbers).

    Returns
    -------
    dict
        Sensor -> ``(samples, recorded steps)`` float32.
    """
    samples = np.asarray(samples, np.int64)
    n, rec = len(samples), job.recorder
    series = {}
    block = block_rows(next(iter(clean.values())).shape[-1])
    for i in range(0, n, block):
        rows = slice(i, min(i + block, n))
        got, dt = conditions.record(
            {k: v[rows].astype(np.float64) if rec else v[rows] for k, v in clean.items()},
            job.dt_simulation,
            rec,
        )
        if abs(dt - job.dt) > 1e-12 * job.dt:
            raise ValueError(f"the recorder gave dt = {dt} s, the settings say {job.dt} s")
        for sensor, x in got.items():
            out = series.setdefault(sensor, np.empty((n, x.shape[-1]), np.float32))
            key = seeds.noise_key(job.cell, sensor)
            for row, k in enumerate(samples[rows]):
                rng = seeds.sample_rng(job.seed, "noise", key, int(k))
                out[i + row] = noise.add_noise(x[row], job.cell.snr_db, rng)
    return series
