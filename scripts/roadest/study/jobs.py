"""Typed, read-only settings of each stage's job, read from the stage's settings mapping
(:mod:`roadest.study.settings`, the form that is hashed, passed by the workflow and stored in an
artifact's metadata). The settings functions write each stage's fields; a job declares their
types, and :func:`from_settings` reads them by name, so no caller rebuilds cars or cells from
strings and no field is listed a second time."""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from collections.abc import Mapping

import numpy as np

from ..units import BAND, KMH
from ..vehicle import QuarterCar
from .design import Cell, thawed

GRID_KEYS = ("sample_start", "sample_stop", "shard")
"""Metadata every artifact carries about its samples."""


def read_upstream(path: str, settings: Mapping, n: int, stage: str, keys=(), **kw):
    """An upstream artifact of ``n`` samples, checked against its stage's ``settings`` (its
    digest, :data:`GRID_KEYS` and ``keys``); ``kw`` as :func:`roadest.artifact_files.read_artifact`."""
    from .. import artifact_files

    meta = {"config_hash": settings["hash"], **{k: settings[k] for k in GRID_KEYS + tuple(keys)}}
    return artifact_files.read_artifact(path, n, meta, stage=stage, **kw)


def _part(settings: Mapping, part: str) -> Mapping:
    """One part (road, car, recorder) of a settings' condition spec, read-only."""
    spec = settings.get("condition_spec", {}).get(part, {})
    return types.MappingProxyType(thawed(spec))


def _typed(hint, value):
    """``value`` as the field type ``hint`` declares it (numbers, tuples, a car)."""
    if hint in (float, int, str):
        return hint(value)
    if hint is QuarterCar:
        return QuarterCar(**value)
    if typing.get_origin(hint) is tuple:
        return tuple(_typed(typing.get_args(hint)[0], v) for v in value)
    return value


@functools.cache
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def from_settings(cls, settings: Mapping, **given):
    """A job of dataclass ``cls`` from a stage's settings mapping: each field read from the
    settings key of its name and converted to its declared type, except those ``given``
    (the fields a job derives: its condition's parts, its cell); a field of type
    :class:`Samples` is the shard the settings name."""
    hints = _hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if f.name in given:
            out[f.name] = given[f.name]
        elif hints[f.name] is Samples:
            out[f.name] = Samples.of(settings)
        else:
            out[f.name] = _typed(hints[f.name], settings[f.name])
    return cls(**out)


class _AtSpeed:
    """A job at one speed, ``speed_kmh`` (km/h)."""

    @property
    def speed(self) -> float:
        """Speed, m/s."""
        return self.speed_kmh * KMH


class _OfCell(_AtSpeed):
    """A job of one cell, at its speed."""

    @property
    def speed_kmh(self) -> float:
        """The cell's speed, km/h."""
        return self.cell.speed_kmh


@dataclasses.dataclass(frozen=True)
class Samples:
    """A shard's samples: indices ``[start, stop)`` of shard ``shard``."""

    shard: int
    start: int
    stop: int

    @classmethod
    def of(cls, settings: Mapping) -> Samples:
        """The samples a stage's settings name."""
        return cls(
            int(settings["shard"]), int(settings["sample_start"]), int(settings["sample_stop"])
        )

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.stop - self.start

    def indices(self) -> np.ndarray:
        """The sample indices, int64."""
        return np.arange(self.start, self.stop, dtype=np.int64)


@dataclasses.dataclass(frozen=True)
class RoadsJob:
    """The roads of one class and condition: spatial profiles of ``length_m`` at ``dx_m``."""

    road_class: str
    condition: str
    road: Mapping
    seed: int
    method: str
    dx_m: float
    length_m: float
    taper_m: float
    band: tuple[float, float]
    samples: Samples

    @classmethod
    def of(cls, s: Mapping) -> RoadsJob:
        """The job of :func:`roadest.study.settings.roads_settings`."""
        return from_settings(cls, s, road=_part(s, "road"), band=_band(s, BAND))


@dataclasses.dataclass(frozen=True)
class ResponsesJob(_AtSpeed):
    """The clean responses of one (road, condition, parameter set, variation, speed)."""

    road_class: str
    condition: str
    param: str
    var_pct: float
    speed_kmh: float
    seed: int
    distribution: str
    nominal_car: QuarterCar
    car: Mapping
    dt: float
    dx_m: float
    sensors: tuple[str, ...]
    samples: Samples

    @classmethod
    def of(cls, s: Mapping) -> ResponsesJob:
        """The job of :func:`roadest.study.settings.responses_settings`."""
        return from_settings(cls, s, car=_part(s, "car"))


@dataclasses.dataclass(frozen=True)
class TruthJob(_AtSpeed):
    """The true road of one (class, condition, speed) on the recorded time grid."""

    speed_kmh: float
    dt: float
    dt_simulation: float
    dx_m: float
    band: tuple[float, float]
    margin_m: float
    samples: Samples

    @classmethod
    def of(cls, s: Mapping) -> TruthJob:
        """The job of :func:`roadest.study.settings.truth_settings`."""
        return from_settings(cls, s, band=_band(s))


@dataclasses.dataclass(frozen=True)
class NoisyJob:
    """What one cell's logger records of the clean responses, with sensor noise."""

    cell: Cell
    seed: int
    recorder: Mapping
    dt: float
    dt_simulation: float
    sensors: tuple[str, ...]
    samples: Samples

    @classmethod
    def of(cls, s: Mapping) -> NoisyJob:
        """The job of :func:`roadest.study.settings.noisy_settings` (the noise of sample ``i`` is
        the same in every condition: the cell's condition is not in its seed key)."""
        cell = Cell(s["road_class"], s["param"], s["var_pct"], s["speed_kmh"], s["snr_db"])
        return from_settings(cls, s, cell=cell, recorder=_part(s, "recorder"))


def _band(s: Mapping, default=None) -> tuple[float, float]:
    """The band a stage's settings name (``band_cycles_per_m``, cycles/m)."""
    return tuple(float(b) for b in s.get("band_cycles_per_m", default))


def _of_cell(cls, by_estimator: Mapping, **given):
    """A job of every estimator of one cell's shard from their settings (name -> mapping),
    read from the first (the cell's fields are the same in each)."""
    s = next(iter(by_estimator.values()))
    return from_settings(cls, s, cell=_cell(s), estimators=tuple(by_estimator), **given)


def _cell(s: Mapping) -> Cell:
    """The cell of an estimator's estimates or errors settings."""
    return Cell(
        s["road_class"], s["param"], float(s["var_pct"]), float(s["speed_kmh"]),
        float(s["snr_db"]), s["condition"],
    )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class EstimatesJob(_OfCell):
    """Every estimator to run on one cell's shard."""

    cell: Cell
    estimators: tuple[str, ...]
    nominal_car: QuarterCar
    sensors: tuple[str, ...]
    dt: float
    samples: Samples

    @classmethod
    def of(cls, estimates: Mapping) -> EstimatesJob:
        """The job of the estimates settings of every estimator (name -> the mapping of
        :func:`roadest.study.settings.estimates_settings`)."""
        return _of_cell(cls, estimates)


@dataclasses.dataclass(frozen=True)
class ErrorsJob(_OfCell):
    """Every estimator to score on one cell's shard, and how."""

    cell: Cell
    estimators: tuple[str, ...]
    dt: float
    band: tuple[float, float]
    margin_m: float
    samples: Samples

    @classmethod
    def of(cls, errors: Mapping) -> ErrorsJob:
        """The job of the errors settings of every estimator (name -> the mapping of
        :func:`roadest.study.settings.errors_settings`)."""
        return _of_cell(cls, errors, band=_band(next(iter(errors.values()))))
