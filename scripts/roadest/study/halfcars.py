"""The study's half-car cells: a condition's half-car (``car: {model: halfcar}``), the true
half-cars of a cell's samples and the phone's acceleration they record. Loaded only for a
half-car condition (:func:`roadest.study.conditions.model`), so the quarter-car cells never
run it."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from .. import halfcar
from . import seeds

PRESETS = {"sedan": halfcar.SEDAN}
"""Half-cars a condition may start from (``preset``; default ``sedan``)."""
SCALED = {
    "m1": ("m_body", "i_pitch"),
    "k1": ("k_front", "k_rear"),
    "c1": ("c_front", "c_rear"),
}
"""The half-car fields each varied quarter-car field's factor scales (the same draws, so the
same common random numbers as the quarter-car cells)."""
FIELDS = tuple(f.name for f in dataclasses.fields(halfcar.HalfCar))
"""The fields of :class:`roadest.halfcar.HalfCar`."""


def half_car(spec: Mapping) -> halfcar.HalfCar:
    """The nominal half-car of a condition's ``car`` part: its ``preset`` (default ``sedan``)
    with any :class:`roadest.halfcar.HalfCar` field given; ``ValueError`` (one line) for an
    unknown field or preset, or a bad value."""
    unknown = sorted(set(spec) - {"model", "preset", *FIELDS})
    if unknown:
        raise ValueError(
            f"half-car: unknown field(s) {unknown}; allowed: model, preset, {', '.join(FIELDS)}"
        )
    preset = spec.get("preset", "sedan")
    if preset not in PRESETS:
        raise ValueError(f"half-car: preset {preset!r} unknown; allowed: {', '.join(PRESETS)}")
    changes = {k: v for k, v in spec.items() if k in FIELDS}
    return PRESETS[preset].replace(**changes)


def true_half_cars(spec: Mapping, factors: Mapping[str, np.ndarray]) -> list[halfcar.HalfCar]:
    """The true half-cars of some samples: the condition's nominal half-car (:func:`half_car`)
    with body mass and pitch inertia scaled by the m1 factor, both springs by k1's and both
    dampers by c1's (:data:`SCALED`; ``factors`` from
    :func:`roadest.study.seeds.variation_factors`)."""
    nominal = half_car(spec)
    n = len(next(iter(factors.values())))
    return [
        nominal.replace(
            **{
                f: getattr(nominal, f) * float(factors[q][i])
                for q, fs in SCALED.items()
                for f in fs
            }
        )
        for i in range(n)
    ]


def sample_half_cars(job, samples) -> list[halfcar.HalfCar]:
    """The true half-cars of some samples of a half-car cell (``job``: its
    :class:`roadest.study.jobs.ResponsesJob`): its nominal half-car with the cell's variation
    factors (the quarter-car cells' draws)."""
    draws = seeds.standard_draws(job.seed, samples, job.distribution)
    factors, _ = seeds.variation_factors(draws, job.param, job.var_pct, job.distribution)
    return true_half_cars(job.car, factors)


def phone(car, profile: np.ndarray, dx: float, speed: float, dt: float) -> np.ndarray:
    """The phone's vertical acceleration (m/s^2) of a half-car driven at ``speed`` over a
    profile (``x = j dx``), on the quarter-car's time grid (:func:`roadest.vehicle.
    road_to_time`: the front axle at ``speed t``; the rear wheel meets the road's first height
    until it reaches the profile), :func:`roadest.halfcar.simulate`."""
    span = (profile.size - 1) * dx
    steps = int(np.floor(span / speed / dt * (1 + 1e-12))) + 1  # as road_to_time's grid
    distance = np.minimum(np.arange(steps) * (speed * dt), span)
    return halfcar.simulate(car, profile, dx, distance, dt).phone


def responses(job, profiles, samples) -> dict[str, np.ndarray]:
    """The phone's acceleration, as ``a1``, of the true half-cars of ``samples``
    (:func:`sample_half_cars`) over their stored ``profiles``: ``(samples, steps)`` float32."""
    cars = sample_half_cars(job, samples)
    rows = [
        phone(c, np.asarray(p, np.float64), job.dx_m, job.speed, job.dt)
        for c, p in zip(cars, profiles)
    ]
    return {"a1": np.array(rows, np.float32)}
