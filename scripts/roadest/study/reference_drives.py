"""A calibration drive for each sample: the sample's own true car over a known reference road.

docs/modules.md (roadest.study.reference_drives) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from .. import halfcar, iso8608, noise, vehicle
from . import conditions, seeds

ROAD_CLASS = "C"
"""ISO 8608 class of the reference road."""
LENGTH_M = 120.0
"""Length of the reference road, m (the drives stop 3 m before its end)."""
SPEED_FACTORS = (0.8, 1.2)
"""The reference drives' speeds as multiples of the cell's speed (two speeds tell a half-car's
wheelbase delay from its own phase)."""
RATE_HZ = 100.0
"""Rate at which the calibration fits the reference drives, Hz (fit band up to 0.2 x rate)."""
TAPER_M = 5.0
"""Half-cosine rise of the reference road from zero, m."""


def road(seed: int, sample: int, dx: float) -> np.ndarray:
    """The reference road of one sample (class :data:`ROAD_CLASS`, stage ``"reference"``).

    Returns
    -------
    ndarray
        Elevation, m, at ``x = j dx``.
    """
    rng = seeds.sample_rng(seed, "reference", seeds.road_key(ROAD_CLASS), int(sample))
    return iso8608.taper(iso8608.profile(ROAD_CLASS, LENGTH_M, dx, rng), dx, TAPER_M)


def _clean(car, profile: np.ndarray, dx: float, speed: float, dt: float) -> np.ndarray:
    """The clean a1 (a quarter-car's body, or a half-car's phone) over the reference road."""
    n = int(np.floor((LENGTH_M - 3.0) / speed / dt)) + 1
    if isinstance(car, halfcar.HalfCar):
        return halfcar.simulate(car, profile, dx, speed * dt * np.arange(n), dt).phone
    road_t = vehicle.road_to_time(profile, dx, speed, dt, duration=(n - 1) * dt)
    return vehicle.simulate(car, road_t[None, :], dt).sensors()["a1"][0]


def _clean_quarter_many(cars, profiles, dx: float, speed: float, dt: float) -> np.ndarray:
    """:func:`_clean` of several quarter-cars (per-sample fields) over their own reference
    roads (rows of ``profiles``) in one call, ``(samples, n)`` (samples are independent in
    :func:`roadest.vehicle.simulate`: the same numbers as one by one)."""
    n = int(np.floor((LENGTH_M - 3.0) / speed / dt)) + 1
    road_t = np.stack(
        [vehicle.road_to_time(p, dx, speed, dt, duration=(n - 1) * dt) for p in profiles]
    )
    return vehicle.simulate(cars, road_t, dt).sensors()["a1"]


def _recorded(a1: np.ndarray, dt: float, recorder: dict, snr_db: float, seed, sample, k: int):
    """One clean reference drive (m/s^2, step ``dt``) as the calibration reads it: recorded
    by the condition's logger, noise of its own stream added, decimated to :data:`RATE_HZ`;
    ``(a1, its time step)``."""
    got, dt_rec = conditions.record({"a1": a1}, dt, recorder)
    rng = seeds.sample_rng(seed, "reference", (99, k), int(sample))
    a1 = noise.add_noise(got["a1"], snr_db, rng)
    q = max(1, int(round(1.0 / (RATE_HZ * dt_rec))))
    if q > 1:
        a1 = scipy.signal.decimate(a1, q, ftype="fir", zero_phase=True)
    return np.asarray(a1, float), dt_rec * q


def drives(
    car, profile: np.ndarray, dx: float, speed: float, dt: float, recorder: dict,
    snr_db: float, seed: int, sample: int,
) -> list[tuple[np.ndarray, float, float]]:  # fmt: skip
    """The reference drives of one sample as the calibration reads them.

    Parameters
    ----------
    car : QuarterCar or HalfCar
        The sample's true vehicle (scalar fields).
    profile : ndarray
        Its reference road (:func:`road`), m.
    dx, dt : float
        Road spacing (m) and simulation step (s).
    speed : float
        The cell's speed, m/s.
    recorder : dict
        The condition's ``recorder`` part (``{}``: the ideal recorder).
    snr_db : float
        The cell's SNR, dB.
    seed, sample : int
        The study's seed and the sample (the noise's own stream).

    Returns
    -------
    list of (ndarray, float, float)
        Per drive: a1 at :data:`RATE_HZ` (m/s^2), its time step (s), its speed (m/s).
    """
    out = []
    for k, factor in enumerate(SPEED_FACTORS):
        v = speed * factor
        a1 = _clean(car, profile, dx, v, dt)
        out.append((*_recorded(a1, dt, recorder, snr_db, seed, sample, k), v))
    return out


def drives_many(
    cars, profiles, dx: float, speed: float, dt: float, recorder: dict, snr_db: float,
    seed: int, samples,
) -> list[list[tuple[np.ndarray, float, float]]]:  # fmt: skip
    """:func:`drives` of several samples, the quarter-cars simulated together.

    Parameters
    ----------
    cars : QuarterCar or sequence of HalfCar
        The samples' true vehicles: a quarter-car with per-sample fields (one row per
        sample), or one half-car per sample.
    profiles : sequence of ndarray
        Their reference roads (:func:`road`), m.
    dx, dt, speed, recorder, snr_db, seed
        As :func:`drives`.
    samples : sequence of int
        The samples.

    Returns
    -------
    list
        Per sample, what :func:`drives` returns for it (the same numbers).
    """
    samples = [int(i) for i in samples]
    if isinstance(cars, vehicle.QuarterCar):
        out = [[] for _ in samples]
        for k, factor in enumerate(SPEED_FACTORS):
            v = speed * factor
            clean = _clean_quarter_many(cars, profiles, dx, v, dt)
            for j, i in enumerate(samples):
                out[j].append((*_recorded(clean[j], dt, recorder, snr_db, seed, i, k), v))
        return out
    return [
        drives(car, prof, dx, speed, dt, recorder, snr_db, seed, i)
        for car, prof, i in zip(cars, profiles, samples)
    ]
