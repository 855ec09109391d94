"""A cell's samples outside the workflow, with exactly the numbers its artifacts hold: the
simulation chain of :mod:`roadest.study.simulation` run stage by stage on the settings the
workflow would pass (:mod:`roadest.study.settings`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import vehicle
from . import settings
from .design import Cell
from .jobs import NoisyJob, ResponsesJob, RoadsJob, TruthJob
from .simulation import recorded, responses, roads, true_cars, true_roads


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
