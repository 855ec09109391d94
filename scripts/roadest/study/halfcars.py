"""The study's half-car cells: a condition's half-car (``car: {model: halfcar}``), the true
half-cars of a cell's samples (the cell's variation and a geometry of their own) and the
phone's acceleration they record. Loaded only for a half-car condition
(:func:`roadest.study.conditions.model`), so the quarter-car cells never run it."""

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
GEOMETRY = {
    "x_phone": 0.3,
    "holder_hz": 0.3,
    "holder_zeta": 0.5,
    "front_share": 0.05,
    "k_tyre": 0.15,
    "m_wheel": 0.2,
    "c_tyre": 500.0,
}
"""Half-widths of each sample's own geometry around the condition's values (uniform draws,
docs/study.md "The half-car cells"): the phone's position +-0.3 m; the holder's frequency
+-30 % and damping ratio +-50 % (a rigid mount stays rigid); the front axle's distance from
the centre of gravity +-0.05 of the wheelbase (the wheelbase, which a surveyor measures, is
kept); each tyre's stiffness +-15 % and each wheel's mass +-20 %; each tyre's damping drawn
from 0 to 500 N s/m."""
GEOMETRY_FIELDS = (
    "x_phone", "holder_hz", "holder_zeta", "a", "b", "k_tyre_front", "k_tyre_rear",
    "m_wheel_front", "m_wheel_rear", "c_tyre_front", "c_tyre_rear",
)  # fmt: skip
"""The half-car fields the geometry draw sets (:func:`geometry`)."""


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


def geometry(nominal: halfcar.HalfCar, seed: int, samples) -> list[dict[str, float | None]]:
    """Each sample's own geometry around a nominal half-car (:data:`GEOMETRY`).

    Parameters
    ----------
    nominal : HalfCar
        The condition's half-car (:func:`half_car`).
    seed : int
        The study's base seed: sample ``i`` draws from
        ``seeds.sample_rng(seed, "geometry", (), i)``, a stream of its own, so the
        variation's draws (and the quarter-car cells) are untouched.
    samples : array_like of int
        Sample indices.

    Returns
    -------
    list of dict
        Per sample, :data:`GEOMETRY_FIELDS` -> value (SI units; ``holder_hz`` None for a
        rigid mount).
    """
    g, out = GEOMETRY, []
    wheelbase = nominal.wheelbase
    for i in np.asarray(samples, dtype=np.int64).ravel():
        rng = seeds.sample_rng(seed, "geometry", (), int(i))
        u, c = rng.uniform(-1.0, 1.0, 8), rng.uniform(0.0, 1.0, 2)
        a = wheelbase * (nominal.a / wheelbase + g["front_share"] * u[3])
        hz = nominal.holder_hz
        out.append({
            "x_phone": nominal.x_phone + g["x_phone"] * u[0],
            "holder_hz": None if hz is None else hz * (1.0 + g["holder_hz"] * u[1]),
            "holder_zeta": nominal.holder_zeta * (1.0 + g["holder_zeta"] * u[2]),
            "a": a,
            "b": wheelbase - a,
            "k_tyre_front": nominal.k_tyre_front * (1.0 + g["k_tyre"] * u[4]),
            "k_tyre_rear": nominal.k_tyre_rear * (1.0 + g["k_tyre"] * u[5]),
            "m_wheel_front": nominal.m_wheel_front * (1.0 + g["m_wheel"] * u[6]),
            "m_wheel_rear": nominal.m_wheel_rear * (1.0 + g["m_wheel"] * u[7]),
            "c_tyre_front": g["c_tyre"] * c[0],
            "c_tyre_rear": g["c_tyre"] * c[1],
        })  # fmt: skip
    return out


def stiffest(nominal: halfcar.HalfCar, lo: float, hi: float) -> halfcar.HalfCar:
    """The half-car with the fastest modes a cell can draw: body mass and inertia at ``lo``
    times, springs at ``hi`` times the nominal's, the stiffest tyres, lightest wheels and
    fastest holder of :data:`GEOMETRY` (for the time step's check)."""
    g = GEOMETRY
    hz = nominal.holder_hz
    return nominal.replace(
        m_body=nominal.m_body * lo, i_pitch=nominal.i_pitch * lo,
        k_front=nominal.k_front * hi, k_rear=nominal.k_rear * hi,
        k_tyre_front=nominal.k_tyre_front * (1 + g["k_tyre"]),
        k_tyre_rear=nominal.k_tyre_rear * (1 + g["k_tyre"]),
        m_wheel_front=nominal.m_wheel_front * (1 - g["m_wheel"]),
        m_wheel_rear=nominal.m_wheel_rear * (1 - g["m_wheel"]),
        holder_hz=None if hz is None else hz * (1 + g["holder_hz"]),
    )  # fmt: skip


def true_half_cars(
    spec: Mapping, factors: Mapping[str, np.ndarray], geometries=None
) -> list[halfcar.HalfCar]:
    """The true half-cars of some samples: the condition's nominal half-car (:func:`half_car`)
    with body mass and pitch inertia scaled by the m1 factor, both springs by k1's and both
    dampers by c1's (:data:`SCALED`; ``factors`` from
    :func:`roadest.study.seeds.variation_factors`), and each sample's geometry
    (``geometries``, one dict per sample from :func:`geometry`; None: the nominal's)."""
    nominal = half_car(spec)
    n = len(next(iter(factors.values())))
    geometries = [{}] * n if geometries is None else list(geometries)
    if len(geometries) != n:
        raise ValueError(f"geometries: one per sample ({n}), got {len(geometries)}")
    return [
        nominal.replace(
            **{
                f: getattr(nominal, f) * float(factors[q][i])
                for q, fs in SCALED.items()
                for f in fs
            },
            **geometries[i],
        )
        for i in range(n)
    ]


def sample_half_cars(job, samples) -> list[halfcar.HalfCar]:
    """The true half-cars of some samples of a half-car cell (``job``: its
    :class:`roadest.study.jobs.ResponsesJob`): its nominal half-car with the cell's variation
    factors (the quarter-car cells' draws) and each sample's own geometry (:func:`geometry`)."""
    draws = seeds.standard_draws(job.seed, samples, job.distribution)
    factors, _ = seeds.variation_factors(draws, job.param, job.var_pct, job.distribution)
    return true_half_cars(job.car, factors, geometry(half_car(job.car), job.seed, samples))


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
