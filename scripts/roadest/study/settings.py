"""What each stage of the workflow's artifacts depends on: its settings and their digest.

The settings of an artifact are a pure function of the config and the artifact's keys
(road class, condition, parameter set, variation, speed, SNR, estimator, shard). They go into
the artifact's metadata, and the workflow passes them as the rule's params, so a change of
any of them re-runs that stage and what depends on it, and nothing else. Each carries the
digest of its own settings (``hash``) and of its upstream stage's (``upstream_hash``).
Cached: the DAG asks for each many times (the config is hashed by identity).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path

from . import conditions
from .design import shard_range, to_float


def digest(*parts) -> str:
    """Short stable hash (hex) of JSON-serialisable settings: the config hash of an artifact."""
    text = json.dumps(parts, sort_keys=True, default=str, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _canonical(value):
    """Dicts with sorted keys and lists for tuples, at every level: Snakemake compares params
    by their text, and a config's key order (e.g. of nominal_car) must not re-run anything."""
    if isinstance(value, Mapping):
        return {k: _canonical(value[k]) for k in sorted(value)}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return value


def _with_hash(stage: str, settings: dict, upstream: str | None = None) -> dict:
    settings = _canonical(dict(settings))
    settings["upstream_hash"] = upstream
    settings["hash"] = digest(stage, settings)
    return settings


def shard_settings(cfg: Mapping, shard) -> dict:
    """``shard``, ``sample_start`` and ``sample_stop`` of a shard of the config's cells."""
    start, stop = shard_range(int(shard), cfg["n_samples"], cfg["shard_size"])
    return {"shard": int(shard), "sample_start": start, "sample_stop": stop}


@functools.cache
def file_digest(path: str) -> str:
    """Short SHA-256 of a file's bytes (a measured profile's content enters its roads'
    digest, so replacing the file re-runs them)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def condition_settings(cfg: Mapping, cond: str, stage: str) -> dict:
    """What a stage's artifacts of condition ``cond`` depend on: its name as the stage
    shares it (:func:`roadest.study.conditions.stage_condition`) and the parts of its spec that
    stage uses (a measured profile with the digest of its file)."""
    spec = conditions.stage_spec(cfg.get("conditions"), cond, stage)
    path = spec.get("road", {}).get("profile")
    if path is not None:
        spec["road"]["profile_sha256"] = file_digest(path)
    return {"condition": cond, "condition_spec": spec}


def stage_condition(cfg: Mapping, cond: str, stage: str) -> str:
    """The condition name under which a stage of condition ``cond`` stores its artifacts:
    ``cond`` if it changes what that stage makes, else ``"paper"`` (shared)."""
    return conditions.stage_condition(cfg.get("conditions"), cond, stage)


def recorded_dt(cfg: Mapping, cond: str) -> float:
    """The time step of what the vehicle records under condition ``cond``, s: the logger's
    ``1 / rate_hz`` when its recorder sets one, else the config's ``dt``."""
    spec = conditions.spec_of(cfg.get("conditions"), cond).get("recorder", {})
    return conditions.recorded_dt(cfg["dt"], spec)


def sensors(cfg: Mapping, cond: str) -> list[str]:
    """The sensors condition ``cond`` records: the config's ``sensors``, or for a half-car
    condition the phone's ``a1`` only (:func:`roadest.study.conditions.sensors_of`)."""
    car = conditions.spec_of(cfg.get("conditions"), cond).get("car", {})
    return list(conditions.sensors_of(car, cfg["sensors"]))


@functools.cache
def roads_settings(cfg: Mapping, road: str, cond: str, shard) -> dict:
    """Settings of the roads of one class, condition and shard (spatial profiles); ``cond``
    is a cell's condition, mapped to the one whose roads it shares (:func:`stage_condition`),
    as in every ``*_settings`` function."""
    cond = stage_condition(cfg, cond, "roads")
    return _with_hash(
        "roads",
        {
            "road_class": road,
            **condition_settings(cfg, cond, "roads"),
            "seed": cfg["seed"],
            "method": cfg["road_method"],
            "dx_m": cfg["dx_m"],
            "length_m": cfg["road_length_m"] + 2 * cfg["margin_m"],
            "taper_m": cfg["taper_m"],
            **_measured_scaling(cfg, cond),
            **shard_settings(cfg, shard),
        },
    )


def _measured_scaling(cfg: Mapping, cond: str) -> dict:
    """The band a measured profile is scaled to its class in (``profile_scale: class``), for
    a roads stage that drives one; nothing otherwise."""
    road = conditions.spec_of(cfg.get("conditions"), cond).get("road", {})
    if "profile" in road and road.get("profile_scale", "class") == "class":
        return {"band_cycles_per_m": list(cfg["band_cycles_per_m"])}
    return {}


@functools.cache
def responses_settings(cfg: Mapping, road: str, cond: str, param: str, var, speed, shard) -> dict:
    """Settings of the clean responses of one (road, condition, parameter set, variation,
    speed) shard."""
    cond = stage_condition(cfg, cond, "responses")
    return _with_hash(
        "responses",
        {
            "road_class": road,
            **condition_settings(cfg, cond, "responses"),
            "param": param,
            "var_pct": to_float(var),
            "speed_kmh": to_float(speed),
            "seed": cfg["seed"],
            "distribution": cfg["distribution"],
            "nominal_car": dict(cfg["nominal_car"]),
            "dt": cfg["dt"],
            "dx_m": cfg["dx_m"],
            "sensors": sensors(cfg, cond),
            **shard_settings(cfg, shard),
        },
        roads_settings(cfg, road, cond, shard)["hash"],
    )


@functools.cache
def truth_settings(cfg: Mapping, road: str, cond: str, speed, shard) -> dict:
    """Settings of the true road of one (class, condition, speed) shard on the time grid of
    what is recorded, and of its IRI, Gd(n0) and class (in the metric's band, on the central
    window)."""
    cond = stage_condition(cfg, cond, "truth")
    return _with_hash(
        "truth",
        {
            "road_class": road,
            **condition_settings(cfg, cond, "truth"),
            "speed_kmh": to_float(speed),
            "dt": recorded_dt(cfg, cond),
            "dt_simulation": cfg["dt"],
            "dx_m": cfg["dx_m"],
            "band_cycles_per_m": list(cfg["band_cycles_per_m"]),
            "margin_m": cfg["margin_m"],
            **shard_settings(cfg, shard),
        },
        roads_settings(cfg, road, cond, shard)["hash"],
    )


@functools.cache
def noisy_settings(cfg: Mapping, road: str, cond: str, param: str, var, speed, snr, shard) -> dict:
    """Settings of the observed signals of one cell's shard: what the condition's recorder
    makes of the clean responses, with sensor noise at the cell's SNR."""
    up = responses_settings(cfg, road, cond, param, var, speed, shard)
    keep = ("road_class", "param", "var_pct", "speed_kmh", "seed")
    return _with_hash(
        "noisy",
        {
            **{k: up[k] for k in keep},
            **condition_settings(cfg, cond, "noisy"),
            "dt": recorded_dt(cfg, cond),
            "dt_simulation": cfg["dt"],
            "snr_db": to_float(snr),
            "sensors": sensors(cfg, cond),
            **shard_settings(cfg, shard),
        },
        up["hash"],
    )


def observes_responses(cfg: Mapping, cond: str, snr) -> bool:
    """True when a cell records its clean responses as they are (no noise, no recorder), so
    no noisy artifact is made and the estimators read the responses."""
    spec = conditions.spec_of(cfg.get("conditions"), cond)
    return to_float(snr) == math.inf and not spec.get("recorder")


def observed_settings(cfg: Mapping, road: str, cond: str, param: str, var, speed, snr, shard):
    """Settings of what a cell's estimators read: its responses for a cell that observes them
    (:func:`observes_responses`), else its noisy signals."""
    if observes_responses(cfg, cond, snr):
        return responses_settings(cfg, road, cond, param, var, speed, shard)
    return noisy_settings(cfg, road, cond, param, var, speed, snr, shard)


@functools.cache
def estimates_settings(
    cfg: Mapping, road: str, cond: str, param: str, var, speed, snr, estimator: str, shard, code
) -> dict:
    """Settings of one estimator's estimates of one cell's shard (an estimator from a
    plug-in also records its distribution and version, so an upgrade re-runs it; an oracle,
    the digest of the true road it reads); ``code`` is the digest of the source files the
    estimator's stage runs (the workflow computes it from their contents), so editing an
    estimator re-runs that estimator only."""
    from .. import estimators

    up = noisy_settings(cfg, road, cond, param, var, speed, snr, shard)
    keep = ("road_class", "condition", "param", "var_pct", "speed_kmh", "snr_db", "dt")
    plugin, oracle = estimators.info(estimator).plugin, estimators.info(estimator).oracle
    truth = truth_settings(cfg, road, cond, speed, shard)["hash"] if oracle else None
    return _with_hash(
        "estimates",
        {
            **{k: up[k] for k in keep},
            "estimator": estimator,
            "code": code,
            "oracle": oracle,
            "sensors": sensors(cfg, cond),
            "nominal_car": dict(cfg["nominal_car"]),
            "responses_hash": responses_settings(cfg, road, cond, param, var, speed, shard)["hash"],
            **({"plugin": plugin} if plugin else {}),
            **({"truth_hash": truth} if oracle else {}),
            **shard_settings(cfg, shard),
        },
        up["hash"],
    )


@functools.cache
def errors_settings(
    cfg: Mapping, road: str, cond: str, param: str, var, speed, snr, estimator: str, shard, code,
    scoring_code,
) -> dict:  # fmt: skip
    """Settings of the errors (every metric, IRI and class per sample) of one estimator's
    estimates of one cell's shard (``code`` as in :func:`estimates_settings`; ``scoring_code``
    the digest of the source files the scoring runs, :data:`roadest.study.sources.PARTS`)."""
    up = estimates_settings(cfg, road, cond, param, var, speed, snr, estimator, shard, code)
    keep = ("road_class", "condition", "param", "var_pct", "speed_kmh", "snr_db", "dt")
    keep += ("estimator", "oracle", "responses_hash")
    return _with_hash(
        "errors",
        {
            **{k: up[k] for k in keep},
            "code": scoring_code,
            "sensors_label": "+".join(cfg["sensors"]),
            "band_cycles_per_m": list(cfg["band_cycles_per_m"]),
            "margin_m": cfg["margin_m"],
            "truth_hash": truth_settings(cfg, road, cond, speed, shard)["hash"],
            **shard_settings(cfg, shard),
        },
        up["hash"],
    )


def run_estimators(names) -> list[str]:
    """The estimators a study runs: the named ones and those whose fits they reuse
    (``fit_from``: ica_oracle takes ica's FastICA fits instead of fitting again)."""
    from .. import estimators

    out = []
    for name in names:
        src = estimators.info(name).fit_from
        out += [n for n in (src, name) if n is not None and n not in out]
    return out
