"""The study's random numbers: one generator per (base seed, stage, cell keys, sample), and
the vehicle variation drawn from them.

docs/modules.md (roadest.study.seeds) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import struct

import numpy as np

from ..units import SENSORS
from ..vehicle import QuarterCar
from .design import PARAMS, Cell

PARAM_FIELDS = {"m": ("m1",), "k": ("k1",), "c": ("c1",), "mkc": ("m1", "k1", "c1")}
"""The vehicle fields each parameter set varies."""
VARIED = ("m1", "k1", "c1")
"""Vehicle fields that can vary, in the order of their standard draws."""
DISTRIBUTIONS = ("uniform", "normal")
"""Laws of the variation (:func:`variation_factors`)."""
FACTOR_BOUNDS = (0.05, 1.95)
"""A varied parameter stays within these multiples of its nominal value (``normal`` draws are
clipped to it; see :func:`variation_factors`)."""
STAGE_IDS = {"roads": 1, "vehicle": 2, "noise": 3, "events": 4, "reference": 5, "geometry": 6}
"""Stage identifiers in the seed keys (never reorder: they fix the random numbers)."""
SENSOR_IDS = {s: i for i, s in enumerate(SENSORS)}
"""Sensor identifiers in the noise's seed keys (a1 0, a2 1, deflection 2)."""


def float_key(value: float) -> int:
    """A non-negative integer that identifies a float exactly (its IEEE 754 bit pattern)."""
    return struct.unpack("<Q", struct.pack("<d", float(value) + 0.0))[0]


def class_key(road_class: str) -> int:
    """Integer key of an ISO 8608 class (A = 0 ... H = 7)."""
    idx = "ABCDEFGH".find(str(road_class))
    if idx < 0 or len(str(road_class)) != 1:
        raise ValueError(f"road_class must be one of A..H, got {road_class!r}")
    return idx


def sample_rng(seed: int, stage: str, key: tuple[int, ...], sample: int) -> np.random.Generator:
    """The generator of one sample at one stage.

    Parameters
    ----------
    seed : int
        Base seed of the study (config ``seed``), >= 0.
    stage : str
        A key of :data:`STAGE_IDS`.
    key : tuple of int
        Non-negative integers identifying the cell (or the part of it the draw depends on).
    sample : int
        Index of the Monte Carlo sample within its cell, >= 0.

    Returns
    -------
    numpy.random.Generator
        PCG64 seeded by ``SeedSequence(seed, spawn_key=(stage id, *key, sample))``.
    """
    if stage not in STAGE_IDS:
        raise ValueError(f"stage must be one of {sorted(STAGE_IDS)}, got {stage!r}")
    if int(seed) < 0 or int(sample) < 0 or any(int(k) < 0 for k in key):
        raise ValueError(
            f"seed, key and sample must be non-negative integers, got {seed}, {key}, {sample}"
        )
    ss = np.random.SeedSequence(
        int(seed), spawn_key=(STAGE_IDS[stage], *map(int, key), int(sample))
    )
    return np.random.default_rng(ss)


def road_key(road_class: str) -> tuple[int, ...]:
    """Seed key of a road: its class only (common random numbers across cells)."""
    return (class_key(road_class),)


def noise_key(cell: Cell, sensor: str) -> tuple[int, ...]:
    """Seed key of the noise of one sensor in one cell (the condition is not part of it: the
    noise of sample ``i`` is the same in every condition)."""
    if sensor not in SENSOR_IDS:
        raise ValueError(f"sensor must be one of {', '.join(SENSOR_IDS)}, got {sensor!r}")
    return (
        class_key(cell.road_class),
        PARAMS.index(cell.param),
        float_key(cell.var_pct),
        float_key(cell.speed_kmh),
        float_key(cell.snr_db),
        SENSOR_IDS[sensor],
    )


def standard_draws(seed: int, samples, distribution: str) -> np.ndarray:
    """The shared standard draws of the vehicle variation, one row per sample.

    ``uniform``: ``u ~ U(-1, 1)``; ``normal``: ``z ~ N(0, 1)``; one column per field of
    :data:`VARIED` (m1, k1, c1). They are keyed by (seed, sample) only, so every cell uses the
    same draws and differs only by their scaling.

    Returns
    -------
    ndarray
        Shape ``(len(samples), 3)``.
    """
    if distribution not in DISTRIBUTIONS:
        raise ValueError(
            f"distribution must be one of {', '.join(DISTRIBUTIONS)}, got {distribution!r}"
        )
    rows = []
    for i in np.asarray(samples, dtype=np.int64).ravel():
        rng = sample_rng(seed, "vehicle", (), int(i))
        rows.append(
            rng.uniform(-1.0, 1.0, 3) if distribution == "uniform" else rng.standard_normal(3)
        )
    return np.array(rows, dtype=float).reshape(-1, 3)


def variation_factors(
    draws: np.ndarray, param: str, var_pct: float, distribution: str
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Multiplicative factors of m1, k1, c1 for one cell, and which samples were bounded.

    Parameters
    ----------
    draws : ndarray
        Standard draws, shape ``(samples, 3)`` (:func:`standard_draws`).
    param : str
        Varied set (:data:`roadest.study.design.PARAMS`): only its fields get a factor other than 1.
    var_pct : float
        Variation p, percent, in [0, 100).
    distribution : {"uniform", "normal"}
        ``uniform``: factor ``1 + p/100 u`` with ``u ~ U(-1, 1)`` (always within (0, 2)).
        ``normal``: p is three standard deviations, factor ``1 + p/300 z``; a factor outside
        :data:`FACTOR_BOUNDS` is clipped to it and the sample is marked bounded.

    Returns
    -------
    factors : dict
        ``{"m1", "k1", "c1"}`` -> factor per sample.
    bounded : ndarray of bool
        True where some factor of the sample was clipped.
    """
    if param not in PARAMS:
        raise ValueError(f"param must be one of {', '.join(PARAMS)}, got {param!r}")
    p = float(var_pct)
    if not 0.0 <= p < 100.0:
        raise ValueError(f"var_pct must be in [0, 100) percent, got {var_pct!r}")
    if distribution not in DISTRIBUTIONS:
        raise ValueError(
            f"distribution must be one of {', '.join(DISTRIBUTIONS)}, got {distribution!r}"
        )
    draws = np.asarray(draws, dtype=float).reshape(-1, 3)
    scale = p / 100.0 if distribution == "uniform" else p / 300.0
    factors, bounded = {}, np.zeros(draws.shape[0], dtype=bool)
    for j, field in enumerate(VARIED):
        if field in PARAM_FIELDS[param]:
            raw = 1.0 + scale * draws[:, j]
            f = np.clip(raw, *FACTOR_BOUNDS)
            bounded |= f != raw
        else:
            f = np.ones(draws.shape[0])
        factors[field] = f
    return factors, bounded


def vehicles(
    nominal: QuarterCar, seed: int, samples, param: str, var_pct: float, distribution: str
) -> tuple[QuarterCar, np.ndarray]:
    """The true vehicles of some samples of a cell.

    Returns
    -------
    car : QuarterCar
        Per-sample fields (m2 and k2 stay nominal).
    bounded : ndarray of bool
        Samples whose draw was clipped (:func:`variation_factors`).
    """
    draws = standard_draws(seed, samples, distribution)
    factors, bounded = variation_factors(draws, param, var_pct, distribution)
    n = draws.shape[0]
    fields = {f: np.full(n, float(getattr(nominal, f))) for f in ("m1", "m2", "k1", "k2", "c1")}
    for f, x in factors.items():
        fields[f] = fields[f] * x
    return QuarterCar(**fields), bounded
