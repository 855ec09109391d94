"""Road estimators: a registry and one entry point.

docs/modules.md (roadest.estimators) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable

import numpy as np

from .. import _checks
from ..vehicle import QuarterCar
from ._modules import declared

SENSORS = ("a1", "a2", "deflection")
CHUNK = 64
"""Samples handed to an estimator at once (keeps memory bounded for large batches)."""
SENSOR_UNITS = {"a1": "m/s^2", "a2": "m/s^2", "deflection": "m"}


@dataclasses.dataclass(frozen=True)
class Estimator:
    """A registered estimator.

    Attributes
    ----------
    name : str
        Registry name.
    func : callable
        ``func(observed, dt, speed, car, truth, **options) -> (road, info)`` on 2-D arrays
        ``(samples, n)``; ``info`` maps names to per-sample arrays and holds ``"flag"``.
    sensors : tuple of str
        Sensors it needs.
    uses : tuple of str
        Sensors it reads when they are recorded (``sensors`` and any optional ones); the
        others need not be loaded.
    fit_from : str or None
        An estimator whose per-sample ``info`` holds fits this one can reuse: passed as the
        option ``fit`` (a dict of per-sample arrays, sliced with the samples), they spare it
        the same computation with the same result (the workflow passes ``ica``'s FastICA
        fits to ``ica_oracle``).
    oracle : bool
        True if it uses the true road.
    module : str
        Source module (the workflow declares it as an input of the estimates stage).
    plugin : str or None
        ``"distribution==version"`` of the installed package that registered it through the
        ``roadest.estimators`` entry-point group; None for roadest's own.
    reference : bool
        True if it takes the option ``reference``: per sample, a calibration drive of the
        sample's own car over a known reference road that is not the scored one
        (:mod:`roadest.study.reference_drives`), which the study makes and passes (it is no oracle).
    """

    name: str
    func: Callable
    sensors: tuple[str, ...]
    oracle: bool
    module: str
    uses: tuple[str, ...] = ()
    fit_from: str | None = None
    plugin: str | None = None
    reference: bool = False


REGISTRY: dict[str, Estimator] = {}
"""The estimators imported so far (their modules register them)."""
_NAMES: list[str] = []  # registered names, in their order
ENTRY_POINT_GROUP = "roadest.estimators"
"""Entry-point group through which installed packages add estimators."""
_PLUGIN_ERRORS: dict[str, str] = {}
_LOADING: list[str | None] = [None]  # the distribution whose plug-in is being imported
_PLUGINS_LOADED: list[bool] = [False]


def __getattr__(name: str):
    if name == "NAMES":  # every registered estimator, plug-ins included: all imported
        load_all()
        own = [n for n in declared() if n in REGISTRY]
        return own + [n for n in _NAMES if n not in own and n in REGISTRY]
    if name == "PLUGIN_ERRORS":  # entry point name -> why it failed to load (one line)
        return load_plugins()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def load_all() -> None:
    """Import every built-in estimator module and every plug-in."""
    for name in declared():
        get(name)
    load_plugins()


def register(
    name: str,
    sensors: tuple[str, ...],
    oracle: bool = False,
    optional: tuple[str, ...] = (),
    fit_from: str | None = None,
    reference: bool = False,
):
    """Decorator that registers an estimator function under ``name``: it needs ``sensors``,
    uses the ``optional`` ones when they are recorded, and accepts the fits of estimator
    ``fit_from`` as its per-sample option ``fit`` (see :class:`Estimator`). A blind estimator
    may not take its fits from an oracle (``ValueError``)."""
    if oracle != name.endswith("_oracle"):
        raise ValueError(f"estimator {name!r}: oracles, and only oracles, are named '*_oracle'")

    unknown = sorted((set(sensors) | set(optional)) - set(SENSORS))
    if unknown:
        raise ValueError(
            f"estimator {name!r}: unknown sensor(s) {unknown}; allowed: {', '.join(SENSORS)}"
        )
    uses = tuple(s for s in SENSORS if s in sensors or s in optional)
    if fit_from is not None and not oracle:
        source = REGISTRY.get(fit_from)
        if fit_from.endswith("_oracle") or (source is not None and source.oracle):
            raise ValueError(
                f"estimator {name!r} is blind: its fit_from must name a blind estimator, not"
                f" the oracle {fit_from!r} (an oracle's fits are shaped by the true road)"
            )

    def wrap(func: Callable) -> Callable:
        if name in REGISTRY and REGISTRY[name].module != func.__module__:
            raise ValueError(
                f"estimator {name!r} is already registered by {REGISTRY[name].module};"
                f" {func.__module__} must choose another name"
            )
        REGISTRY[name] = Estimator(
            name,
            func,
            tuple(sensors),
            oracle,
            func.__module__,
            uses,
            fit_from,
            _LOADING[-1],
            reference,
        )
        if name not in _NAMES:
            _NAMES.append(name)
        return func

    return wrap


def get(name: str) -> Estimator:
    """The registered estimator ``name``, its module imported on first use (a built-in one's,
    or the plug-ins' when roadest does not know it); ``ValueError`` naming the known ones
    otherwise (and the plug-ins that failed to load, if any)."""
    if name not in REGISTRY and name in declared():
        importlib.import_module(declared()[name]["module"])
    if name not in REGISTRY:
        load_plugins()
    if name not in REGISTRY:
        known = __getattr__("NAMES")
        raise ValueError(
            f"unknown estimator {name!r}; known estimators: {', '.join(known)}"
            + plugin_failures_note()
        )
    return REGISTRY[name]


@dataclasses.dataclass(frozen=True)
class Info:
    """What the workflow needs to know of an estimator to plan its jobs (the fields of
    :class:`Estimator` but its function)."""

    name: str
    module: str
    sensors: tuple[str, ...]
    oracle: bool
    fit_from: str | None
    reference: bool
    plugin: str | None


def info(name: str) -> Info:
    """An estimator's name, module, sensors, oracle, ``fit_from``, ``reference`` and plug-in: for a
    built-in one not yet imported, as its ``register`` decorator declares them (its module is
    not imported); else from :func:`get`."""
    if name not in REGISTRY and name in declared():
        d = declared()[name]
        fields = (tuple(d["sensors"]), bool(d["oracle"]), d["fit_from"], bool(d["reference"]))
        return Info(name, d["module"], *fields, None)
    e = get(name)
    return Info(e.name, e.module, e.sensors, e.oracle, e.fit_from, e.reference, e.plugin)


def plugin_failures_note() -> str:
    """``""``, or a sentence naming every estimator plug-in that failed to load and why."""
    if not _PLUGIN_ERRORS:
        return ""
    return "; plug-ins that failed to load: " + "; ".join(
        v for _, v in sorted(_PLUGIN_ERRORS.items())
    )


def load_plugins() -> dict[str, str]:
    """Import every module declared in the ``roadest.estimators`` entry-point group
    (:func:`importlib.metadata.entry_points`), so that it registers its estimators.

    A plug-in that raises on import, or registers no estimator, is recorded in
    :data:`PLUGIN_ERRORS` (the entry point, its distribution and the exception, one line)
    and skipped. Scans the entry points once, when first called.

    Returns
    -------
    dict
        :data:`PLUGIN_ERRORS`.
    """
    from importlib.metadata import entry_points

    if _PLUGINS_LOADED[0]:
        return _PLUGIN_ERRORS
    _PLUGINS_LOADED[0] = True

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = f"{ep.dist.name}=={ep.dist.version}" if ep.dist is not None else ep.value
        where = f"entry point {ep.name} = {ep.value} of {dist}"
        before = len(REGISTRY)
        _LOADING.append(dist)
        try:
            ep.load()
        except Exception as exc:  # a broken plug-in must not stop roadest
            first = (str(exc).strip().splitlines() or [""])[0]
            _PLUGIN_ERRORS[ep.name] = f"{where} failed to load: {type(exc).__name__}: {first}"
            continue
        finally:
            _LOADING.pop()
        if len(REGISTRY) == before:
            _PLUGIN_ERRORS[ep.name] = f"{where} registered no estimator"
    return _PLUGIN_ERRORS


def _prepare(est: Estimator, observed: dict, dt: float, speed: float, car: QuarterCar, truth):
    if not isinstance(observed, dict):
        raise ValueError(
            "observed must be a dict mapping sensor names (a1, a2, deflection) to arrays"
        )
    unknown = set(observed) - set(SENSORS)
    if unknown:
        raise ValueError(
            f"observed has unknown sensor(s) {sorted(unknown)}; allowed: {', '.join(SENSORS)}"
        )
    missing = [s for s in est.sensors if s not in observed]
    if missing:
        raise ValueError(
            f"estimator {est.name!r} needs sensor(s) {', '.join(est.sensors)}; missing: {', '.join(missing)}"
        )
    dt = _checks.positive("dt", dt)
    speed = _checks.positive("speed", speed)
    if not isinstance(car, QuarterCar):
        raise ValueError(f"car must be a roadest.vehicle.QuarterCar, got {type(car).__name__}")
    if car.n_samples is not None:
        raise ValueError(
            "car is the nominal vehicle the estimator believes in: its fields must be scalars"
        )
    arrays = {s: _checks.finite_signal(f"observed[{s!r}]", observed[s]) for s in observed}
    shapes = {a.shape for a in arrays.values()}
    if len(shapes) > 1:
        raise ValueError(f"observed sensors must share one shape, got {sorted(shapes)}")
    shape = shapes.pop()
    if est.oracle:
        if truth is None:
            raise ValueError(f"estimator {est.name!r} is an oracle: it needs truth (the true road)")
        truth = _checks.finite_signal("truth", truth)
        if truth.shape != shape:
            raise ValueError(f"truth must have the observed shape {shape}, got {truth.shape}")
        truth = np.atleast_2d(truth)
    elif truth is not None:
        raise ValueError(f"estimator {est.name!r} is blind: it must not be given truth")
    rows = {s: np.atleast_2d(a) for s, a in arrays.items()}
    return rows, dt, speed, truth, shape


def estimate_with_info(
    name: str, observed: dict, dt: float, speed: float, car: QuarterCar, truth=None, **options
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Estimate the road and return per-sample diagnostics; see the module docstring.

    Returns
    -------
    road : ndarray
        Estimated road, m, shape of the observed signals; always finite.
    info : dict
        Per-sample arrays (shape ``(samples,)``, or 0-D for 1-D input), including ``"flag"``.
    """
    est = get(name)
    rows, dt, speed, truth, shape = _prepare(est, observed, dt, speed, car, truth)
    n_rows = next(iter(rows.values())).shape[0]
    fit = options.pop("fit", None)
    if fit is not None:
        if est.fit_from is None:
            raise ValueError(f"estimator {name!r} takes no stored fit (option 'fit')")
        fit = {k: np.asarray(v) for k, v in fit.items()}
        bad = {k: v.shape for k, v in fit.items() if v.ndim == 0 or v.shape[0] != n_rows}
        if bad:
            raise ValueError(f"fit must hold one row per sample ({n_rows}); got shapes {bad}")
    ref = options.pop("reference", None)
    if ref is not None and not est.reference:
        raise ValueError(f"estimator {name!r} takes no reference drives (option 'reference')")
    roads, infos = [], []
    for i0 in range(0, n_rows, CHUNK):  # bounded memory whatever the batch size
        part = slice(i0, i0 + CHUNK)
        if fit is not None:
            options["fit"] = {k: v[part] for k, v in fit.items()}
        if ref is not None:
            options["reference"] = {k: np.asarray(v)[part] for k, v in ref.items()}
        road, info = est.func(
            {s: a[part] for s, a in rows.items()},
            dt,
            speed,
            car,
            None if truth is None else truth[part],
            **options,
        )
        roads.append(np.asarray(road, dtype=float))
        infos.append(info)
    road = np.concatenate(roads)
    info = {k: np.concatenate([np.atleast_1d(i[k]) for i in infos]) for k in infos[0]}
    bad = ~np.all(np.isfinite(road), axis=-1)
    flag = np.asarray(info.get("flag", np.zeros(road.shape[0], bool)), dtype=bool) | bad
    converged = np.asarray(info.get("converged", np.ones(road.shape[0], bool)), dtype=bool)
    road[bad] = 0.0
    info = {**info, "flag": flag, "converged": converged}
    if len(shape) == 1:
        return road[0], {k: np.asarray(v)[0] for k, v in info.items()}
    return road, info


def estimate(
    name: str, observed: dict, dt: float, speed: float, car: QuarterCar, truth=None, **options
) -> np.ndarray:
    """Estimate the road (m) on the observed time grid; see the module docstring.

    Parameters
    ----------
    name : str
        A registered estimator (:data:`NAMES`).
    observed : dict
        Sensor name -> array ``(n,)`` or ``(samples, n)``.
    dt : float
        Time step, s.
    speed : float
        Vehicle speed, m/s.
    car : QuarterCar
        Nominal vehicle, scalar fields.
    truth : ndarray, optional
        True road, for oracles only.
    **options
        Estimator-specific options.

    Returns
    -------
    ndarray
        Estimated road elevation, m, shape of the observed signals.
    """
    return estimate_with_info(name, observed, dt, speed, car, truth, **options)[0]


def is_oracle(name: str) -> bool:
    """True if estimator ``name`` uses the true road."""
    return get(name).oracle


def recording_names() -> list[str]:
    """The estimators a recording can be estimated with: neither an oracle (the true road)
    nor one that needs the study's reference drives (``Estimator.reference``)."""
    return [n for n in __getattr__("NAMES") if not (get(n).oracle or get(n).reference)]
