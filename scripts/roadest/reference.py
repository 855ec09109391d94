"""A calibration drive for each sample: the sample's own true car over a known reference road.

docs/modules.md (roadest.reference) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from . import conditions, halfcar, iso8608, noise, seeds, vehicle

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
        a1, dt_rec = conditions.record({"a1": _clean(car, profile, dx, v, dt)}, dt, recorder)
        rng = seeds.sample_rng(seed, "reference", (99, k), int(sample))
        a1 = noise.add_noise(a1["a1"], snr_db, rng)
        q = max(1, int(round(1.0 / (RATE_HZ * dt_rec))))
        if q > 1:
            a1 = scipy.signal.decimate(a1, q, ftype="fir", zero_phase=True)
        out.append((np.asarray(a1, float), dt_rec * q, v))
    return out
