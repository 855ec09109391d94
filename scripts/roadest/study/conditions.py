"""Realism conditions: named departures from the paper's world, in the road, the car and
the recorder.

docs/modules.md (roadest.study.conditions) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import iso8608, vehicle
from ..units import BAND

PAPER = "paper"
"""The paper's world: no departure (the condition of Tables 3 to 8)."""
PARTS = ("road", "car", "recorder")
"""The three parts a condition may change."""
HALF_CAR = "halfcar"
"""``car: {model: halfcar, ...}``: the true vehicle is a half-car with a phone (roadest.halfcar)."""
MODEL_MODULES = {HALF_CAR: "roadest.study.halfcars"}
"""The module that simulates each vehicle model a condition's ``car`` part may name
(``model``), imported only for that model's cells (:func:`model`)."""
HALF_CAR_SENSORS = ("a1",)
"""What a half-car condition records: the phone's vertical acceleration, stored as ``a1``."""
PROFILE_SCALES = ("class", "none")
"""``class``: a measured profile is scaled so its Gd(n0) (fitted over the metric's band on the
whole profile) is the cell's road class's geometric mean; ``none``: its own elevations."""

STAGE_PARTS = {
    "roads": ("road",),
    "responses": ("road", "car"),
    "truth": ("road", "recorder"),
    "noisy": ("road", "car", "recorder"),
}
"""The parts of a condition each stage's artifacts depend on (truth: the recorder's sample
rate sets the time grid the true road is given on); the estimates and their errors depend on
all of them, as the noisy signals do."""


def spec_of(conditions: Mapping | None, name: str) -> Mapping:
    """The spec of condition ``name`` (``{}`` for :data:`PAPER`); ``KeyError`` if unknown."""
    if name == PAPER:
        return {}
    return (conditions or {})[name]


def stage_condition(conditions: Mapping | None, name: str, stage: str) -> str:
    """The condition whose artifacts a stage of condition ``name`` shares: ``name`` if the
    condition changes a part that stage depends on (:data:`STAGE_PARTS`), else ``paper``.

    So a condition that changes only the recorder shares the paper's roads and responses,
    and one that changes only the car shares the paper's roads and true roads.
    """
    spec = spec_of(conditions, name)
    parts = STAGE_PARTS[stage]
    if stage == "truth":
        changes = "road" in spec or spec.get("recorder", {}).get("rate_hz") is not None
    else:
        changes = any(p in spec for p in parts)
    return name if changes else PAPER


def stage_spec(conditions: Mapping | None, name: str, stage: str) -> dict:
    """The parts of condition ``name`` a stage depends on (for its settings and digest)."""
    spec = spec_of(conditions, name)
    out = {p: dict(spec[p]) for p in STAGE_PARTS[stage] if p in spec}
    if stage == "truth" and "recorder" in out:
        out["recorder"] = {"rate_hz": out["recorder"].get("rate_hz")}
    return out


# ---- the road ----------------------------------------------------------------------------


def measured_profile(path: str | Path, dx: float) -> np.ndarray:
    """A measured profile file as a road: read (roadest.profile_files: CSV ``distance_m,
    elevation_m`` or ERD), resampled to ``dx``, grade removed (a high-pass at the low end of
    the ISO band).

    Parameters
    ----------
    path : path
        The profile file.
    dx : float
        Spacing of the study's roads, m.

    Returns
    -------
    ndarray
        Elevation, m, on ``x = i dx``.
    """
    from .. import profile_files

    distance, elevation, _ = profile_files.read_profile(path)
    _, z = profile_files.resample(distance, elevation, dx)
    return profile_files.remove_grade(z, dx)


def measured_window(profile: np.ndarray, n: int, dx: float, rng: np.random.Generator) -> np.ndarray:
    """A window of ``n`` points of a (long) measured profile, at a random offset.

    Parameters
    ----------
    profile : ndarray
        The measured road, m, on ``x = i dx`` (:func:`measured_profile`), ``>= n`` points.
    n : int
        Points of the window.
    dx : float
        Spacing, m.
    rng : numpy.random.Generator
        Draws the offset (uniform over the whole windows that fit).

    Returns
    -------
    ndarray
        ``(n,)`` elevation, m, its mean removed.
    """
    if profile.size < n:
        raise ValueError(
            f"the measured profile holds {(profile.size - 1) * dx:.1f} m, a run needs"
            f" {(n - 1) * dx:.1f} m"
        )
    start = int(rng.integers(0, profile.size - n + 1))
    out = profile[start : start + n]
    return out - out.mean()


def road(
    spec: Mapping,
    road_class: str,
    length_m: float,
    dx: float,
    rng: np.random.Generator,
    *,
    method: str = "spectral",
    taper_m: float = 0.0,
    measured: np.ndarray | None = None,
    band: tuple[float, float] = BAND,
    events_rng: np.random.Generator | None = None,
) -> np.ndarray:
    """One sample's road under a condition's ``road`` part.

    Parameters
    ----------
    spec : mapping
        The condition's ``road`` part (``{}``: the paper's ISO 8608 road of waviness 2).
    road_class : str
        ISO 8608 class: the level of the stochastic road, or of a measured profile scaled to
        it (``profile_scale: class``, the default).
    length_m, dx : float
        Length and spacing of the road, m.
    rng : numpy.random.Generator
        The sample's road generator (the same in every condition: common random numbers, so
        the w = 2.5 road of sample i has the phases of the paper's road of sample i).
    method : {"spectral", "white_noise"}
        ISO 8608 generator.
    taper_m : float
        Half-cosine rise from zero over the first metres (after the events are added).
    measured : ndarray, optional
        The measured road (:func:`measured_profile`) when the spec names a ``profile``.
    band : (float, float)
        Band of the Gd(n0) fit that scales a measured window to the class, cycles/m.
    events_rng : numpy.random.Generator, optional
        The sample's generator of the events drawn at a rate (``event_rates``).

    Returns
    -------
    ndarray
        Elevation, m, at ``x = i dx``.
    """
    from .. import features

    n = iso8608.n_points(length_m, dx)
    if "profile" in spec:
        if measured is None:
            raise ValueError("a measured-profile condition needs the profile (measured=)")
        out = measured_window(measured, n, dx, rng)
        if spec.get("profile_scale", "class") == "class":
            gd = float(iso8608.fit_gd_n0(out, dx, tuple(band)))
            out = out * math.sqrt(iso8608.GD_N0[road_class] / gd)
    else:
        w = float(spec.get("waviness", iso8608.WAVINESS))
        out = iso8608.profile(road_class, length_m, dx, rng, method, waviness=w)
    events = list(spec.get("events", ()))
    for rate in spec.get("event_rates", ()):
        template = {k: v for k, v in rate.items() if k != "rate_per_km"}
        if events_rng is None:
            raise ValueError("events drawn at a rate need their generator (events_rng=)")
        events += features.random_events(length_m, rate["rate_per_km"], template, events_rng)
    if events:
        out = features.add_events(out, dx, events, spec.get("envelope_m", features.ENVELOPE_M))
    return iso8608.taper(out, dx, taper_m)


# ---- the car and the recorder ------------------------------------------------------------


def is_half_car(spec: Mapping | None) -> bool:
    """True when a condition's ``car`` part describes a half-car (``model: halfcar``)."""
    return bool(spec) and spec.get("model") == HALF_CAR


def model_module(spec: Mapping | None) -> str | None:
    """The module that simulates a condition's vehicle model (:data:`MODEL_MODULES`), or None
    for the quarter-car."""
    return MODEL_MODULES.get(spec.get("model")) if spec else None


def model(spec: Mapping | None):
    """The module of a condition's vehicle model (:func:`model_module`), imported, or None."""
    name = model_module(spec)
    return None if name is None else importlib.import_module(name)


def sensors_of(spec: Mapping | None, sensors) -> tuple[str, ...]:
    """The sensors a condition records: :data:`HALF_CAR_SENSORS` for a half-car ``car`` part
    (the phone), else the study's ``sensors``."""
    return HALF_CAR_SENSORS if is_half_car(spec) else tuple(sensors)


def true_car(car: vehicle.QuarterCar, spec: Mapping) -> vehicle.QuarterCar:
    """The study's (varied) car with a condition's ``car`` part: the fields beyond the paper
    (``c2``, ``damper_ratio``, ``k3``, ``bump_stop_m``, ``k_bump``, ``lift_off``). A half-car
    part leaves the quarter-car as it is (its draws' factors make the half-car,
    :func:`roadest.study.halfcars.true_half_cars`; the quarter-car's fields are what the errors
    table records)."""
    if is_half_car(spec):
        return car
    unknown = sorted(set(spec) - set(vehicle.OPTIONAL_FIELDS))
    if unknown:
        raise ValueError(
            f"car condition: unknown field(s) {unknown}; allowed: {', '.join(vehicle.OPTIONAL_FIELDS)}"
        )
    return car.replace(**dict(spec)) if spec else car


def record(signals: Mapping[str, np.ndarray], dt: float, spec: Mapping):
    """What the condition's logger records of clean signals (:func:`roadest.logger_model.record`
    with the ``recorder`` part as its keywords); ``(signals, dt)`` unchanged for ``{}``."""
    if not spec:
        return dict(signals), dt
    from .. import logger_model

    return logger_model.record(signals, dt, **dict(spec))


def recorded_dt(dt: float, spec: Mapping) -> float:
    """The time step of what is recorded: ``1 / rate_hz`` of the ``recorder`` part, else
    ``dt``, s."""
    rate = spec.get("rate_hz") if spec else None
    return dt if rate is None else 1.0 / float(rate)


def recorded_road(profile: np.ndarray, dx: float, speed: float, dt: float, dt_rec: float):
    """The true road under the tyre at the recorded instants, m: the spatial ``profile``
    (``x = j dx``) seen at ``speed`` on the logger's grid ``t = k dt_rec`` over the run the
    simulation covers at ``dt`` (the grid :func:`record` returns)."""
    if dt_rec == dt:
        return vehicle.road_to_time(profile, dx, speed, dt)
    n_sim = vehicle.time_steps((np.shape(profile)[-1] - 1) * dx / speed, dt)
    return vehicle.road_to_time(profile, dx, speed, dt_rec, duration=(n_sim - 1) * dt)
