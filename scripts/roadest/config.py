"""The study's configuration: load, validate, check, and a typed read-only view.

docs/modules.md (roadest.config) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import types
from collections.abc import Mapping, Sequence
from pathlib import Path

from . import vehicle
from .study import design
from .study.design import to_float
from .study.seeds import FACTOR_BOUNDS
from .units import KMH, SENSORS

SCHEMA = Path(__file__).resolve().parent / "data" / "config.schema.yaml"
"""The config's JSON schema (package data; the workflow validates with it too)."""
DEFAULT = Path(__file__).resolve().parent / "data" / "config.yaml"
"""The default study (the paper's), the base every overlay is merged over: package data,
``config/config.yaml`` of the checkout (a link to it there, a copy in an installed wheel)."""


class ConfigError(ValueError):
    """A configuration that cannot run; the message is one line naming the key and the
    allowed range (the workflow prints it as ``Config error: <message>``)."""


# ---- loading ----------------------------------------------------------------------------


def merge(base: Mapping, overlay: Mapping) -> dict:
    """``overlay`` merged over ``base`` as Snakemake's ``--configfile`` does: mappings merge
    key by key, recursively; any other value (a list, a number) replaces the base's."""
    out = copy.deepcopy(dict(base))
    for key, value in overlay.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def read_yaml(path: str | Path, *, mapping: bool = True):
    """A YAML mapping from a file (any YAML document with ``mapping=False``);
    :class:`ConfigError` if unreadable or not a mapping."""
    import yaml

    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"{path}: not valid YAML ({first})") from None
    if data is None:
        return {}
    if mapping and not isinstance(data, dict):
        raise ConfigError(
            f"{path}: a config file must be a YAML mapping, got {type(data).__name__}"
        )
    return data


def load(
    paths: str | Path | Sequence[str | Path] = (), *, base: str | Path | None = DEFAULT
) -> Config:
    """Load, merge, validate and check a configuration.

    Parameters
    ----------
    paths : path or sequence of paths
        Overlays merged in order over ``base`` (as ``--configfile`` files are).
    base : path or None
        The base configuration (default: the paper's study, :data:`DEFAULT`, which an
        installed package carries); None to start from an empty mapping (then the overlays
        must give every key).

    Returns
    -------
    Config
        The checked, read-only configuration.

    Raises
    ------
    ConfigError
        One line naming the first offending key and its allowed range.
    """
    raw: dict = {} if base is None else read_yaml(base)
    for path in [paths] if isinstance(paths, str | Path) else paths:
        raw = merge(raw, read_yaml(path))
    return validate(raw)


def validate(raw: Mapping, *, schema: str | Path = SCHEMA) -> Config:
    """Check a merged configuration (schema, then semantics) and return its read-only view;
    :class:`ConfigError` on the first problem (see the module docstring)."""
    raw = copy.deepcopy(dict(raw))
    check_schema(raw, schema)
    check_semantics(raw)
    return Config.from_mapping(raw)


# ---- 1. the schema ----------------------------------------------------------------------


def _key_path(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _load_schema(path: str | Path) -> dict:
    import yaml

    # the package's own file: libyaml's loader where PyYAML has it (ten times faster)
    return yaml.load(Path(path).read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def check_schema(raw: Mapping, schema: str | Path = SCHEMA) -> None:
    """Validate against the JSON schema; the first error as one :class:`ConfigError` line.

    The error reported is the validator's first, and within a ``oneOf``/``anyOf`` its
    deepest sub-error; the allowed range comes from the schema's ``description`` of the
    offending value (or of its parent).
    """
    import jsonschema

    spec = _load_schema(schema)
    validator = jsonschema.validators.validator_for(spec)(spec)
    err = next(iter(validator.iter_errors(raw)), None)
    if err is None:
        return
    best = err
    for sub in err.context or ():
        if len(sub.absolute_path) >= len(best.absolute_path):
            best = sub
    key = _key_path(list(best.absolute_path))
    desc = best.schema.get("description") if isinstance(best.schema, dict) else None
    parent = err.schema.get("description") if isinstance(err.schema, dict) else None
    allowed = desc or parent or ""
    if best.validator == "additionalProperties":
        props = best.schema.get("properties", {})
        extra = sorted(set(best.instance) - set(props))
        raise ConfigError(
            f"unknown key(s) {', '.join(map(str, extra))} in {key}; allowed keys: {', '.join(props)}"
        )
    msg = best.message if len(best.message) < 160 else best.message[:157] + "..."
    raise ConfigError(f"{key}: {msg}" + (f" (allowed: {allowed})" if allowed else ""))


# ---- 2. the checks a schema cannot express (shared with the command line) ---------------


def check_snr_db(value, key: str = "snr_db") -> float:
    """An SNR in dB: a real number or +inf (clean); :class:`ConfigError` otherwise."""
    try:
        x = to_float(value)
    except ValueError:
        x = math.nan
    if math.isnan(x) or x == -math.inf:
        raise ConfigError(f"{key} = {value!r}: must be a number of dB or inf")
    return x


def check_speed(value, key: str = "speed_kmh", unit: str = "km/h") -> float:
    """A speed, finite and > 0 (in ``unit``, which the message names); returns it."""
    try:
        x = to_float(value)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise ConfigError(f"{key} = {value!r}: must be a finite speed > 0 {unit}")
    return x


def check_sensors(values, key: str = "sensors") -> tuple[str, ...]:
    """A non-empty list of distinct sensors from :data:`SENSORS`."""
    if isinstance(values, str) or not isinstance(values, Sequence) or not values:
        raise ConfigError(f"{key} = {values!r}: must be a non-empty list from {', '.join(SENSORS)}")
    for i, s in enumerate(values):
        if s not in SENSORS:
            raise ConfigError(f"{key}[{i}] = {s!r}: must be one of {', '.join(SENSORS)}")
    if len(set(values)) != len(values):
        raise ConfigError(f"{key} = {list(values)}: each sensor at most once")
    return tuple(values)


def check_car(fields: Mapping, key: str = "car", *, optional: bool = False) -> vehicle.QuarterCar:
    """A quarter-car from a mapping of its fields (SI units), each checked.

    Parameters
    ----------
    fields : mapping
        The keys ``m1``, ``m2`` (kg), ``k1``, ``k2`` (N/m), ``c1`` (N s/m), each a finite
        number > 0; with ``optional``, also any of :data:`roadest.vehicle.OPTIONAL_FIELDS`
        (``c2`` N s/m >= 0, ``damper_ratio`` > 0, ``k3`` N/m^3 >= 0, ``bump_stop_m`` m > 0,
        ``k_bump`` N/m >= 0, ``lift_off`` true/false).
    key : str
        How the message names the mapping (``nominal_car``, ``car file x.yaml``).
    optional : bool
        Accept the fields beyond the paper's car (a real car's departures from it).

    Returns
    -------
    QuarterCar
    """
    names = vehicle.FIELDS
    extra = vehicle.OPTIONAL_FIELDS if optional else ()
    units = ", ".join(f"{f} ({vehicle.UNITS[f]})" for f in names)
    wanted = f"the keys {units}" + (f" and optionally {', '.join(extra)}" if extra else "")
    if not isinstance(fields, Mapping):
        raise ConfigError(f"{key} must be a mapping with {wanted}; got {type(fields).__name__}")
    missing = [f for f in names if f not in fields]
    unknown = sorted(str(k) for k in fields if k not in names + extra)
    if missing or unknown:
        detail = "; ".join(
            x
            for x in (
                missing and f"missing {', '.join(missing)}",
                unknown and f"unknown {', '.join(unknown)}",
            )
            if x
        )
        exactly = "" if extra else "exactly "
        raise ConfigError(f"{key} must have {exactly}{wanted}: {detail}")
    values = {}
    for f in names:
        v = fields[f]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool)
        if not ok or not (math.isfinite(float(v)) and float(v) > 0):
            raise ConfigError(
                f"{key}: {f} must be a finite number > 0 {vehicle.UNITS[f]}, got {v!r}"
            )
        values[f] = float(v)
    for f in extra:
        if f in fields:
            v = fields[f]
            if f != "lift_off" and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ConfigError(f"{key}: {f} must be a number ({vehicle.UNITS[f]}), got {v!r}")
            if f == "lift_off" and not isinstance(v, bool):
                raise ConfigError(f"{key}: lift_off must be true or false, got {v!r}")
            values[f] = v
    try:
        return vehicle.QuarterCar(**values)
    except ValueError as exc:  # the car's own checks of the fields beyond the paper's
        raise ConfigError(f"{key}: {exc}") from None


def extreme_cars(nominal: vehicle.QuarterCar, max_var_pct: float, distribution: str):
    """The study's most extreme vehicles: m1 and k1 at the corners of the variation
    (``uniform``: 1 -+ p/100; ``normal``: :data:`FACTOR_BOUNDS`), for the time-step bound."""
    if distribution == "uniform":
        lo, hi = 1 - max_var_pct / 100, 1 + max_var_pct / 100
    else:
        lo, hi = FACTOR_BOUNDS
    return [
        nominal.replace(m1=nominal.m1 * fm, k1=nominal.k1 * fk)
        for fm in (lo, hi)
        for fk in (lo, hi)
    ]


def check_dt(
    dt: float, cars, key: str = "dt", which: str = "the study's stiffest, lightest vehicle"
) -> float:
    """A time step (s) at most a tenth of the wheel-hop period of every car in ``cars``
    (``which`` names them in the message)."""
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} = {dt!r}: must be a finite number > 0 (s)") from None
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"{key} = {dt!r}: must be a finite number > 0 (s)")
    limit = min(vehicle.max_stable_dt(c) for c in cars)
    if dt > limit:
        raise ConfigError(
            f"{key} = {dt} s: must be <= {limit:.3g} s (a tenth of the wheel-hop period of {which})"
        )
    return dt


def check_estimator(name: str, sensors: Sequence[str], key: str = "estimators") -> None:
    """A registered estimator (built in or from a plug-in) whose sensors are recorded."""
    from . import estimators

    try:
        est = estimators.info(name)  # a built-in one is not imported
    except ValueError:
        raise ConfigError(
            f"{key} = {name!r}: unknown; registered estimators: {', '.join(estimators.NAMES)}"
            + estimators.plugin_failures_note()
        ) from None
    need = [s for s in est.sensors if s not in sensors]
    if need:
        raise ConfigError(f"sensors = {list(sensors)}: estimator {name!r} needs {', '.join(need)}")


def check_semantics(raw: Mapping) -> None:
    """The checks the schema cannot express (the module docstring lists them), on a mapping
    that passed :func:`check_schema`; :class:`ConfigError` on the first failure."""
    from . import iso8608

    for name, spec in raw["studies"].items():
        for i, v in enumerate(spec["snr_db"]):
            check_snr_db(v, f"studies.{name}.snr_db[{i}]")
    lo, hi = raw["band_cycles_per_m"]
    n1, n2 = iso8608.ISO_BAND
    if not (n1 <= lo < hi <= n2):
        raise ConfigError(
            f"band_cycles_per_m = {[lo, hi]}: must satisfy {n1} <= low < high <= {n2}"
            " cycles/m (the ISO 8608 band)"
        )
    for name, spec in raw["studies"].items():  # the schema lets .inf through
        for i, v in enumerate(spec["speeds_kmh"]):
            check_speed(v, f"studies.{name}.speeds_kmh[{i}]")
    top = max(to_float(s) for sp in raw["studies"].values() for s in sp["speeds_kmh"])
    nyq = 0.5 / raw["dt"]
    if hi * top * KMH >= nyq:
        raise ConfigError(
            f"band_cycles_per_m high end {hi} cycles/m at {top} km/h is above the"
            f" Nyquist frequency of dt = {raw['dt']} s; use high < {nyq / (top * KMH):.3g}"
        )
    nominal = check_car(raw["nominal_car"], "nominal_car")
    pmax = max(to_float(v) for sp in raw["studies"].values() for v in sp["variations_pct"])
    check_dt(raw["dt"], [nominal, *extreme_cars(nominal, pmax, raw["distribution"])])
    for i, name in enumerate(raw["estimators"]):
        check_estimator(name, raw["sensors"], f"estimators[{i}]")
    if raw["taper_m"] > raw["margin_m"]:
        raise ConfigError(
            f"taper_m = {raw['taper_m']} m: must be <= margin_m ({raw['margin_m']} m), so"
            " the taper stays outside the evaluated window"
        )
    check_extra_estimators(raw)
    check_conditions(raw)
    cells = set(design.cells(raw))
    for road in design.road_classes(raw, condition="paper"):
        if design.figure_cell(raw, road) not in cells:
            raise ConfigError(
                f"figure_cell = {dict(raw['figure_cell'])}: not a cell of the study for road"
                f" class {road} (pick param, var_pct, speed_kmh, snr_db of a study)"
            )


def check_conditions(raw: Mapping) -> None:
    """The realism conditions (``conditions:`` and each study's ``conditions`` list): names
    defined, ``paper`` not redefined, each condition's road (:func:`check_road_condition`),
    car (:func:`check_car_condition`) and recorder (:func:`check_recorder_condition`);
    :class:`ConfigError` on the first failure."""
    from .study import conditions as cond

    defined = raw.get("conditions") or {}
    if cond.PAPER in defined:
        raise ConfigError(
            f"conditions.{cond.PAPER}: the name is reserved for the paper's world (no"
            " departure); give your condition another name"
        )
    top_kmh: dict[str, float] = {}
    for sname, spec in raw["studies"].items():
        for i, name in enumerate(spec.get("conditions", [cond.PAPER])):
            if name != cond.PAPER and name not in defined:
                raise ConfigError(
                    f"studies.{sname}.conditions[{i}] = {name!r}: not a condition; defined:"
                    f" {', '.join([cond.PAPER, *sorted(defined)])}"
                )
            fastest = max(to_float(v) for v in spec["speeds_kmh"])
            top_kmh[name] = max(top_kmh.get(name, 0.0), fastest)
    nominal = check_car(raw["nominal_car"], "nominal_car")
    for name, spec in defined.items():
        key = f"conditions.{name}"
        check_road_condition(spec.get("road", {}), raw, f"{key}.road")
        if spec.get("car"):
            check_car_condition(spec["car"], nominal, raw, f"{key}.car")
        check_recorder_condition(
            spec.get("recorder", {}), raw, top_kmh.get(name), f"{key}.recorder"
        )


def check_road_condition(road: Mapping, raw: Mapping, key: str) -> None:
    """A condition's ``road`` part: a measured profile or a waviness (not both; a waviness
    other than 2 needs the spectral generator), road events inside the run, events drawn at
    a rate valid, a measured profile readable and long enough."""
    import numpy as np

    from . import features
    from .study import conditions as cond

    run_m = raw["road_length_m"] + 2 * raw["margin_m"]
    if "profile" in road and "waviness" in road:
        raise ConfigError(
            f"{key}: waviness shapes an ISO 8608 road, and a measured profile has its own;"
            " give one of them"
        )
    if road.get("waviness", 2.0) != 2.0 and raw["road_method"] == "white_noise":
        raise ConfigError(
            f"{key}.waviness = {road['waviness']}: road_method white_noise models w = 2"
            " only; use road_method: spectral"
        )
    try:
        features.check_events(road.get("events", []), length_m=run_m)
    except ValueError as exc:
        raise ConfigError(f"{key}.events: {exc}") from None
    for j, rate in enumerate(road.get("event_rates", [])):
        template = {k: v for k, v in rate.items() if k != "rate_per_km"}
        try:
            features.random_events(run_m, rate["rate_per_km"], template, np.random.default_rng(0))
        except ValueError as exc:
            raise ConfigError(f"{key}.event_rates[{j}]: {exc}") from None
    if "profile" in road:
        try:
            measured = cond.measured_profile(road["profile"], raw["dx_m"])
        except (ValueError, OSError) as exc:
            raise ConfigError(f"{key}.profile: {exc}") from None
        have = (measured.size - 1) * raw["dx_m"]
        if have < run_m:
            raise ConfigError(
                f"{key}.profile = {road['profile']!r}: holds {have:.1f} m of road, a run needs"
                f" {run_m:g} m (road_length_m + 2 margin_m)"
            )


def check_recorder_condition(rec: Mapping, raw: Mapping, top_kmh: float | None, key: str) -> None:
    """A condition's ``recorder`` part: a logger rate of at least twice the band's upper
    frequency at ``top_kmh`` (the top speed of the studies that use the condition; None if
    none does) and at most ``1/dt``, the recorder's other settings valid."""
    from . import logger_model

    rate, hi, dt = rec.get("rate_hz"), raw["band_cycles_per_m"][1], raw["dt"]
    if rate is not None and top_kmh is not None:
        need = 2 * hi * top_kmh * KMH
        if rate < need:
            raise ConfigError(
                f"{key}.rate_hz = {rate} Hz: must be >= {need:.3g} Hz (twice the band's upper"
                f" frequency, {hi} cycles/m at {top_kmh:g} km/h)"
            )
    if rate is not None and rate > 1 / dt:
        raise ConfigError(
            f"{key}.rate_hz = {rate} Hz: must be <= 1/dt = {1 / dt:g} Hz (the logger samples"
            " the simulation)"
        )
    if rec:
        try:
            logger_model.check_settings(dt, raw["sensors"], **rec)
        except ValueError as exc:
            raise ConfigError(f"{key}: {exc}") from None


def check_car_condition(car: Mapping, nominal: vehicle.QuarterCar, raw: Mapping, key: str) -> None:
    """A condition's ``car`` part: the quarter-car's departures (:func:`roadest.study.conditions.
    true_car`), or a half-car (``model: halfcar``): its fields valid (:func:`roadest.study.
    halfcars.half_car`), no quarter-car field, ``dt`` within a tenth of the fastest mode of
    its most extreme variation and geometry (:func:`roadest.study.halfcars.stiffest`), and, if
    a study runs it, every estimator able to run on ``a1`` alone."""
    from . import estimators, halfcar
    from .study import conditions as cond
    from .study import halfcars

    if not cond.is_half_car(car):
        extra = sorted(
            k
            for k in ("preset",) + tuple(f.name for f in dataclasses.fields(halfcar.HalfCar))
            if k in car
        )
        if extra:
            raise ConfigError(f"{key}: {', '.join(extra)} describe a half-car: add model: halfcar")
        try:
            cond.true_car(nominal, car)
        except ValueError as exc:
            raise ConfigError(f"{key}: {exc}") from None
        return
    try:
        base = halfcars.half_car(car)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key}: {exc}") from None
    pmax = max(to_float(v) for sp in raw["studies"].values() for v in sp["variations_pct"])
    lo, hi = (1 - pmax / 100, 1 + pmax / 100) if raw["distribution"] == "uniform" else FACTOR_BOUNDS
    limit = halfcar.max_stable_dt(halfcars.stiffest(base, lo, hi))
    if raw["dt"] > limit:
        raise ConfigError(
            f"dt = {raw['dt']} s: must be <= {limit:.3g} s for {key} (a tenth of the fastest mode"
            " of its lightest, stiffest half-car)"
        )
    condition = key.split(".")[1]  # key: conditions.<name>.car
    if not any(condition in sp.get("conditions", ()) for sp in raw["studies"].values()):
        return  # defined but run by no study: its estimators need not run on it
    for name in [*raw["estimators"], *extra_estimators(raw)]:
        need = [s for s in estimators.info(name).sensors if s not in cond.HALF_CAR_SENSORS]
        if need:
            raise ConfigError(
                f"{key}: a half-car records a1 only; estimator {name!r} needs {', '.join(need)}"
            )


def extra_estimators(raw: Mapping) -> list[str]:
    """The estimators some study adds to ``estimators`` for its own cells (its
    ``extra_estimators``), in first-seen order."""
    out: list[str] = []
    for spec in raw["studies"].values():
        out += [e for e in design.extra_estimators(spec) if e not in out]
    return out


def check_extra_estimators(raw: Mapping) -> None:
    """Each study's ``extra_estimators``: registered, sensors recorded, not already in
    ``estimators``, on defined conditions (those the study does not list run nothing, so an
    overlay may replace the study's conditions)."""
    for sname, spec in raw["studies"].items():
        for name, on in design.extra_estimators(spec).items():
            key = f"studies.{sname}.extra_estimators.{name}"
            check_estimator(name, raw["sensors"], key)
            if name in raw["estimators"]:
                raise ConfigError(f"{key}: already in estimators (every cell runs it)")
            defined = ["paper", *(raw.get("conditions") or {})]
            for c in on:  # a condition the study does not list (an overlay's) runs nothing
                if c not in defined:
                    raise ConfigError(
                        f"{key}: {c!r} is not a condition; defined: {', '.join(defined)}"
                    )


# ---- the read-only view -----------------------------------------------------------------


def frozen(value):
    """A deep read-only copy: mappings as :class:`types.MappingProxyType`, lists as tuples."""
    if isinstance(value, Mapping):
        return types.MappingProxyType({k: frozen(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(frozen(v) for v in value)
    return value


thawed = design.thawed
"""A plain, mutable deep copy of a :func:`frozen` value (dicts and lists)."""


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """One study of the config: the full product of its lists is its cells.

    Attributes
    ----------
    road_classes : tuple of str
        ISO 8608 classes.
    parameters : tuple of str
        Varied parameter sets (``m``, ``k``, ``c``, ``mkc``).
    variations_pct : tuple of float
        Variations, percent.
    speeds_kmh : tuple of float
        Speeds, km/h.
    snr_db : tuple of float
        SNR of every sensor, dB (``inf``: clean).
    conditions : tuple of str
        Realism conditions (``("paper",)``: the paper's world).
    """

    road_classes: tuple[str, ...]
    parameters: tuple[str, ...]
    variations_pct: tuple[float, ...]
    speeds_kmh: tuple[float, ...]
    snr_db: tuple[float, ...]
    conditions: tuple[str, ...] = ("paper",)


@dataclasses.dataclass(frozen=True, eq=False)
class Config(Mapping):
    """A checked configuration, read-only: typed attributes for every key, and mapping
    access (``cfg["studies"]["noise"]["snr_db"]``) to the values as written, deep-frozen.

    Attributes
    ----------
    seed, n_samples, shard_size : int
        Base seed, Monte Carlo samples per cell, samples per artifact.
    dt : float
        Time step, s.
    road_length_m, margin_m, dx_m, taper_m : float
        Evaluated length, margin at each end, road spacing and taper, m.
    road_method, distribution, headline_metric : str
    sensors, estimators : tuple of str
    nominal_car : QuarterCar
        The vehicle the estimators believe in, SI units.
    band_cycles_per_m : (float, float)
        Metric band, cycles/m.
    figure_cell : mapping
    studies : mapping of str to StudySpec
    conditions : mapping
        The realism conditions by name (``paper``, the paper's world, is implicit).
    raw : mapping
        Every key as written (deep-frozen); :meth:`to_dict` gives a plain copy.
    """

    seed: int
    n_samples: int
    shard_size: int
    dt: float
    road_length_m: float
    margin_m: float
    dx_m: float
    taper_m: float
    road_method: str
    distribution: str
    sensors: tuple[str, ...]
    nominal_car: vehicle.QuarterCar
    estimators: tuple[str, ...]
    headline_metric: str
    band_cycles_per_m: tuple[float, float]
    figure_cell: Mapping
    studies: Mapping[str, StudySpec]
    conditions: Mapping
    raw: Mapping

    @classmethod
    def from_mapping(cls, raw: Mapping) -> Config:
        """The view of a mapping that passed :func:`check_schema` and :func:`check_semantics`."""
        studies = {
            name: StudySpec(
                tuple(spec["road_classes"]),
                tuple(spec["parameters"]),
                tuple(float(v) for v in spec["variations_pct"]),
                tuple(float(v) for v in spec["speeds_kmh"]),
                tuple(to_float(v) for v in spec["snr_db"]),
                tuple(spec.get("conditions", ["paper"])),
            )
            for name, spec in raw["studies"].items()
        }
        return cls(
            seed=int(raw["seed"]),
            n_samples=int(raw["n_samples"]),
            shard_size=int(raw["shard_size"]),
            dt=float(raw["dt"]),
            road_length_m=float(raw["road_length_m"]),
            margin_m=float(raw["margin_m"]),
            dx_m=float(raw["dx_m"]),
            taper_m=float(raw["taper_m"]),
            road_method=str(raw["road_method"]),
            distribution=str(raw["distribution"]),
            sensors=tuple(raw["sensors"]),
            nominal_car=check_car(raw["nominal_car"], "nominal_car"),
            estimators=tuple(raw["estimators"]),
            headline_metric=str(raw["headline_metric"]),
            band_cycles_per_m=(
                float(raw["band_cycles_per_m"][0]),
                float(raw["band_cycles_per_m"][1]),
            ),
            figure_cell=frozen(raw["figure_cell"]),
            studies=types.MappingProxyType(studies),
            conditions=frozen(raw.get("conditions") or {}),
            raw=frozen(raw),
        )

    # One checked config is one object: compared and hashed by identity (the study's
    # settings are cached per config).
    __eq__ = object.__eq__
    __hash__ = object.__hash__

    def __getitem__(self, key):
        return self.raw[key]

    def __iter__(self):
        return iter(self.raw)

    def __len__(self) -> int:
        return len(self.raw)

    def to_dict(self) -> dict:
        """The configuration as plain, mutable dicts and lists (a copy)."""
        return thawed(self.raw)
