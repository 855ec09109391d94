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
        got = drive(car.take(rows), profiles[rows], job.dx_m, job.speed, job.dt, job.sensors)
        for k, x in got.items():
            series.setdefault(k, np.empty((n, x.shape[-1]), np.float32))[rows] = x
    return series


def drive(
    car: vehicle.QuarterCar, profiles, dx: float, speed: float, dt: float, sensors
) -> dict[str, np.ndarray]:
    """The quarter-car ``car`` driven over spatial ``profiles`` (``x = j dx``, m) at a constant
    ``speed`` (m/s), simulated at step ``dt`` (s): the clean signals of ``sensors``.

    The chain's vehicle step, for one run or a block of them (``profiles`` of shape
    ``(points,)`` or ``(samples, points)``, a car with per-sample fields for a block).

    Returns
    -------
    dict
        Sensor -> float64 signal on ``t = k dt`` (m/s^2, or m for ``deflection``).
    """
    road_t = vehicle.road_to_time(np.asarray(profiles, np.float64), dx, speed, dt)
    out = vehicle.simulate(car, road_t, dt).sensors()
    return {k: out[k] for k in sensors}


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

        def rng(sensor, row, first=i):
            key = seeds.noise_key(job.cell, sensor)
            return seeds.sample_rng(job.seed, "noise", key, int(samples[first + row]))

        got, dt = record(
            {k: v[rows].astype(np.float64) if rec else v[rows] for k, v in clean.items()},
            job.dt_simulation, rec, job.cell.snr_db, rng,
        )  # fmt: skip
        if abs(dt - job.dt) > 1e-12 * job.dt:
            raise ValueError(f"the recorder gave dt = {dt} s, the settings say {job.dt} s")
        for sensor, x in got.items():
            series.setdefault(sensor, np.empty((n, x.shape[-1]), np.float32))[rows] = x
    return series


def record(
    clean: dict[str, np.ndarray], dt: float, recorder: dict, snr_db: float, rng
) -> tuple[dict[str, np.ndarray], float]:
    """What a logger records of clean signals: the ``recorder`` part of a condition
    (:func:`roadest.study.conditions.record`; ``{}`` the ideal one), then white noise at
    ``snr_db`` (dB, against each signal's own power; ``inf`` for none).

    The chain's logger step, for one run or a block of them (signals of shape ``(steps,)``
    or ``(samples, steps)``).

    Parameters
    ----------
    clean : dict
        Sensor -> clean signal on ``t = k dt``.
    dt : float
        Their time step, s.
    recorder : dict
        The logger (``rate_hz`` and the keywords of :func:`roadest.logger_model.record`).
    snr_db : float
        Signal-to-noise ratio, dB.
    rng : callable
        ``rng(sensor, row)`` -> the :class:`numpy.random.Generator` of that signal's noise
        (``row`` 0 for a single run); called once per signal, sensor by sensor in ``clean``'s
        order.

    Returns
    -------
    signals : dict
        Sensor -> recorded noisy signal, float64.
    dt : float
        The recorded time step, s.
    """
    got, dt_rec = conditions.record(clean, dt, recorder)
    out = {}
    for sensor, x in got.items():
        rows = [noise.add_noise(r, snr_db, rng(sensor, j)) for j, r in enumerate(np.atleast_2d(x))]
        out[sensor] = np.array(rows).reshape(np.shape(x))
    return out, dt_rec
