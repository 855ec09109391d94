"""The study's simulation chain, stage by stage: roads, true vehicles and their clean
responses, the true road on the recorded grid, and what the logger records with sensor noise.

Each function takes a stage's typed job (:mod:`roadest.study.jobs`) and the previous
stage's values as the workflow stores them (float32), works in blocks of samples
(:func:`roadest.study.design.block_rows`, bounded memory; each sample is computed on its own, so
blocks give the numbers of one batch), and draws its random numbers from the study's one
scheme (:func:`roadest.study.seeds.sample_rng`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import halfcar, metrics, noise, vehicle
from . import conditions, seeds
from .design import Cell, block_rows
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


def true_half_cars(job: ResponsesJob, samples) -> list:
    """The true half-cars of some samples of a half-car condition: its nominal half-car with
    the cell's variation factors (the quarter-car cells' draws, :func:`roadest.study.conditions.
    true_half_cars`)."""
    draws = seeds.standard_draws(job.seed, samples, job.distribution)
    factors, _ = seeds.variation_factors(draws, job.param, job.var_pct, job.distribution)
    return conditions.true_half_cars(job.car, factors)


def half_car_phone(car, profile: np.ndarray, dx: float, speed: float, dt: float) -> np.ndarray:
    """The phone's vertical acceleration (m/s^2) of a half-car driven at ``speed`` over a
    profile (``x = j dx``), on the quarter-car's time grid (:func:`roadest.vehicle.
    road_to_time`: the front axle at ``speed t``; the rear wheel meets the road's first height
    until it reaches the profile), :func:`roadest.halfcar.simulate`."""
    span = (profile.size - 1) * dx
    steps = int(np.floor(span / speed / dt * (1 + 1e-12))) + 1  # as road_to_time's grid
    distance = np.minimum(np.arange(steps) * (speed * dt), span)
    return halfcar.simulate(car, profile, dx, distance, dt).phone


def responses(
    job: ResponsesJob, car: vehicle.QuarterCar, profiles, samples=None
) -> dict[str, np.ndarray]:
    """The clean responses of the true vehicles ``car`` over the stored ``profiles``; for a
    half-car condition, the phone's acceleration as ``a1`` of the true half-cars of
    ``samples`` (:func:`true_half_cars`).

    Returns
    -------
    dict
        Sensor of ``job.sensors`` -> ``(samples, steps)`` float32 (m/s^2, or m).
    """
    n = profiles.shape[0]
    if conditions.is_half_car(job.car):
        cars = true_half_cars(job, samples)
        rows = [
            half_car_phone(c, np.asarray(p, np.float64), job.dx_m, job.speed, job.dt)
            for c, p in zip(cars, profiles)
        ]
        return {"a1": np.array(rows, np.float32)}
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
    condition's logger records, and what scoring needs of it (:func:`roadest.metrics.
    truth_summary`: IRI, Gd(n0), class, computed before the float32 storage).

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
        parts.append(metrics.truth_summary(part, job.dt, job.speed, job.band, job.margin_m))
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


def references(job: ResponsesJob, recorder, snr_db: float, samples) -> dict[str, np.ndarray]:
    """The calibration drives of some samples (:mod:`roadest.reference`): each sample's own
    true car (as :func:`true_cars`, or :func:`true_half_cars`) over its own reference road at
    the cell's speed times :data:`roadest.reference.SPEED_FACTORS`, recorded by the
    condition's logger (``recorder``) with noise at ``snr_db``, as the option ``reference``
    of an estimator that takes it (:mod:`roadest.estimators.calibrated`: the arrays it reads).
    The half-car fields handed on (``half_<field>``) are the condition's NOMINAL half-car, the
    calibration's starting point and what it holds (masses, tyres, wheelbase): never the
    sample's true car, which only drives the reference road.
    """
    from .. import reference

    samples = np.asarray(samples, np.int64)
    half = conditions.is_half_car(job.car)
    cars = true_half_cars(job, samples) if half else true_cars(job, samples)[0]
    nominal = conditions.half_car(job.car) if half else None  # what the surveyor assumes
    rows = []
    for j, i in enumerate(samples):
        car = cars[j] if half else cars.take(slice(j, j + 1))
        road = reference.road(job.seed, int(i), job.dx_m)
        got = reference.drives(car, road, job.dx_m, job.speed, job.dt, dict(recorder), snr_db, job.seed, int(i))  # fmt: skip
        rows.append((road, got, nominal if half else None))
    out = {"road": np.array([r[0] for r in rows]), "dx": np.full(len(rows), job.dx_m)}
    for k in range(len(rows[0][1])):
        width = max(r[1][k][0].size for r in rows)
        a = np.full((len(rows), width), np.nan)
        for j, r in enumerate(rows):
            a[j, : r[1][k][0].size] = r[1][k][0]
        out |= {f"a1_{k}": a, f"dt_{k}": np.array([r[1][k][1] for r in rows])}
        out[f"speed_{k}"] = np.array([r[1][k][2] for r in rows])
    out["half_model"] = np.full(len(rows), float(half))
    for f in (f.name for f in dataclasses.fields(halfcar.HalfCar)):
        v = [np.nan if r[2] is None or getattr(r[2], f) is None else getattr(r[2], f) for r in rows]
        out[f"half_{f}"] = np.array(v, float)
    return out


@dataclasses.dataclass(frozen=True)
class Simulation:
    """A cell's samples as the workflow's artifacts hold them.

    Attributes
    ----------
    samples : ndarray
        Sample indices, int64.
    road : ndarray
        Spatial road profiles, ``(samples, points)`` at ``dx_m``, m (float32, as stored).
    car : QuarterCar
        The true vehicles (per-sample fields), with the condition's car part.
    bounded : ndarray of bool
        Samples whose variation draw was clipped.
    responses : dict
        Sensor -> clean responses on the simulation grid, float32.
    observed : dict
        Sensor -> what the estimators read: the recorded noisy signals (or, for a clean cell
        with the ideal recorder, the responses), float32.
    true_road : ndarray
        The true road on the recorded grid, float32, m.
    truth : dict
        ``iri_true`` (m/km), ``gd_true`` (m^3), ``class_true`` per sample.
    dt : float
        Time step of ``observed`` and ``true_road``, s.
    speed : float
        Speed, m/s.
    """

    samples: np.ndarray
    road: np.ndarray
    car: vehicle.QuarterCar
    bounded: np.ndarray
    responses: dict
    observed: dict
    true_road: np.ndarray
    truth: dict
    dt: float
    speed: float


def simulate(cfg, cell: Cell, samples) -> Simulation:
    """A cell's samples, for given sample indices, with exactly the numbers the workflow's
    artifacts hold (every sample is computed on its own, so any indices give the values of
    the shard that holds them).

    Parameters
    ----------
    cfg : roadest.config.Config
        A checked configuration (:func:`roadest.config.load`).
    cell : roadest.study.design.Cell
        A cell of the study (its condition defined in ``cfg``).
    samples : sequence of int
        Sample indices, >= 0.

    Returns
    -------
    Simulation
    """
    from . import settings

    samples = np.asarray(samples, dtype=np.int64).reshape(-1)
    r, c, p = cell.road_class, cell.condition, cell.param
    v, s, snr = cell.var_pct, cell.speed_kmh, cell.snr_db
    road = roads(RoadsJob.of(settings.roads_settings(cfg, r, c, 0)), samples).astype(np.float32)
    rjob = ResponsesJob.of(settings.responses_settings(cfg, r, c, p, v, s, 0))
    car, bounded = true_cars(rjob, samples)
    clean = responses(rjob, car, road, samples)
    tjob = TruthJob.of(settings.truth_settings(cfg, r, c, s, 0))
    true_road, truth = true_roads(tjob, road)
    if settings.observes_responses(cfg, c, snr):
        observed = clean
    else:
        njob = NoisyJob.of(settings.noisy_settings(cfg, r, c, p, v, s, snr, 0))
        observed = recorded(njob, clean, samples)
    return Simulation(samples, road, car, bounded, clean, observed, true_road, truth, tjob.dt, tjob.speed)  # fmt: skip
