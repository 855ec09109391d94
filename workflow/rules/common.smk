# Shared helpers of the workflow: config checks, the study's cells, paths, each stage's
# settings (params: a change re-runs the stage), and the library sources each stage imports
# (declared as inputs, so editing one re-runs that stage and what depends on it, nothing else).

import ast
import functools
import math
import os
import re
import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

SCRIPTS = Path(workflow.basedir) / "scripts"

# glibc's allocator hands every array above its mmap threshold fresh pages from the kernel
# and returns them on free, so a job that builds and drops many (samples, steps) arrays pays
# the first touch of each page again and again (slow on virtualised hosts: ~3.5 ms per MB
# here). Keeping freed memory in the heap for reuse halves the time of vehicle.simulate and
# of the metrics; peak memory is unchanged. Jobs inherit these from the environment; a user's
# own settings win.
for _key, _value in {
    "MALLOC_MMAP_THRESHOLD_": "4294967296",
    "MALLOC_TRIM_THRESHOLD_": "4294967296",
    "MALLOC_TOP_PAD_": "268435456",
}.items():
    os.environ.setdefault(_key, _value)

sys.path.insert(0, str(SCRIPTS))

import roadest.study as study  # noqa: E402  (the library of this checkout)


def config_error(message):
    """Stop before any job runs with a one-line message and no traceback."""
    sys.exit(f"Config error: {message}")


def _key_path(path):
    out = ""
    for part in path:
        out += (
            f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
        )
    return out or "(top level)"


def _schema_check(cfg):
    """snakemake.utils.validate against the JSON schema, reported as one line."""
    try:
        validate(cfg, "../schemas/config.schema.yaml")
    except WorkflowError as exc:
        err = exc.__cause__ or exc.__context__  # the jsonschema ValidationError
        if not hasattr(err, "absolute_path"):
            err = None
        if err is None:
            config_error(str(exc).splitlines()[0])
        best = err
        for sub in getattr(err, "context", None) or ():
            if len(sub.absolute_path) >= len(best.absolute_path):
                best = sub
        key = _key_path(list(best.absolute_path))
        desc = best.schema.get("description") if isinstance(best.schema, dict) else None
        parent = err.schema.get("description") if isinstance(err.schema, dict) else None
        allowed = desc or parent or ""
        if best.validator == "additionalProperties":
            extra = sorted(set(best.instance) - set(best.schema.get("properties", {})))
            allowed = "allowed keys: " + ", ".join(best.schema.get("properties", {}))
            config_error(
                f"unknown key(s) {', '.join(map(str, extra))} in {key}; {allowed}"
            )
        msg = best.message if len(best.message) < 160 else best.message[:157] + "..."
        config_error(f"{key}: {msg}" + (f" (allowed: {allowed})" if allowed else ""))


def _check_semantics(cfg):
    """The checks the schema cannot express."""
    from roadest import estimators, iso8608, vehicle

    for name, spec in cfg["studies"].items():
        for i, v in enumerate(spec["snr_db"]):
            try:
                x = study.to_float(v)
            except ValueError:
                x = math.nan
            if math.isnan(x) or x == -math.inf:
                config_error(
                    f"studies.{name}.snr_db[{i}] = {v!r}: must be a number of dB or inf"
                )
    lo, hi = cfg["band_cycles_per_m"]
    n1, n2 = iso8608.ISO_BAND
    if not (n1 <= lo < hi <= n2):
        config_error(
            f"band_cycles_per_m = {[lo, hi]}: must satisfy {n1} <= low < high <= {n2}"
            " cycles/m (the ISO 8608 band)"
        )
    speeds = [
        study.to_float(s) for sp in cfg["studies"].values() for s in sp["speeds_kmh"]
    ]
    nyq = 0.5 / cfg["dt"]
    if hi * max(speeds) * study.KMH >= nyq:
        config_error(
            f"band_cycles_per_m high end {hi} cycles/m at {max(speeds)} km/h is above the"
            f" Nyquist frequency of dt = {cfg['dt']} s; use high < {nyq / (max(speeds) * study.KMH):.3g}"
        )
    nominal = vehicle.QuarterCar(**cfg["nominal_car"])
    # The most extreme vehicles of the study: every varied field at its largest factor.
    pmax = max(
        study.to_float(v)
        for sp in cfg["studies"].values()
        for v in sp["variations_pct"]
    )
    if cfg["distribution"] == "uniform":
        lo_f, hi_f = 1 - pmax / 100, 1 + pmax / 100
    else:
        lo_f, hi_f = study.FACTOR_BOUNDS
    limit = vehicle.max_stable_dt(nominal)
    for fm in (lo_f, hi_f):
        for fk in (lo_f, hi_f):
            car = nominal.replace(m1=nominal.m1 * fm, k1=nominal.k1 * fk)
            limit = min(limit, vehicle.max_stable_dt(car))
    if cfg["dt"] > limit:
        config_error(
            f"dt = {cfg['dt']} s: must be <= {limit:.3g} s (a tenth of the wheel-hop period"
            " of the study's stiffest, lightest vehicle)"
        )
    for i, name in enumerate(cfg["estimators"]):
        if name not in estimators.NAMES:
            config_error(
                f"estimators[{i}] = {name!r}: unknown; registered estimators:"
                f" {', '.join(estimators.NAMES)}"
            )
        need = [s for s in estimators.get(name).sensors if s not in cfg["sensors"]]
        if need:
            config_error(
                f"sensors = {cfg['sensors']}: estimator {name!r} needs {', '.join(need)}"
            )
    if cfg["taper_m"] > cfg["margin_m"]:
        config_error(
            f"taper_m = {cfg['taper_m']} m: must be <= margin_m ({cfg['margin_m']} m), so"
            " the taper stays outside the evaluated window"
        )
    fc = cfg["figure_cell"]
    cell_set = set(study.cells(cfg))
    for road in study.road_classes(cfg):
        c = study.Cell(
            road,
            fc["param"],
            study.to_float(fc["var_pct"]),
            study.to_float(fc["speed_kmh"]),
            study.to_float(fc["snr_db"]),
        )
        if c not in cell_set:
            config_error(
                f"figure_cell = {dict(fc)}: not a cell of the study for road class {road}"
                " (pick param, var_pct, speed_kmh, snr_db of a study)"
            )


_schema_check(config)
_check_semantics(config)

# ---- the study -------------------------------------------------------------------------

CELLS = study.cells(config)
RESPONSES = study.response_keys(config)
CLASSES = study.road_classes(config)
ESTIMATORS = list(config["estimators"])


def _with_fit_sources(names):
    """The estimators to run: the configured ones and those whose fits they reuse
    (``fit_from``: ica_oracle takes ica's FastICA fits instead of fitting again)."""
    from roadest import estimators

    out = []
    for name in names:
        src = estimators.get(name).fit_from
        out += [n for n in (src, name) if n is not None and n not in out]
    return out


RUN_ESTIMATORS = _with_fit_sources(ESTIMATORS)
N_SHARDS = study.n_shards(config["n_samples"], config["shard_size"])
SHARDS = list(range(N_SHARDS))
SENSORS = list(config["sensors"])
SENSORS_LABEL = "+".join(SENSORS)


def _alternatives(values):
    return "|".join(re.escape(v) for v in sorted(set(values)))


WILDCARDS = {
    "road": _alternatives(CLASSES),
    "param": _alternatives(c.param for c in CELLS),
    "var": _alternatives(study.fmt(c.var_pct) for c in CELLS),
    "speed": _alternatives(study.fmt(c.speed_kmh) for c in CELLS),
    "snr": _alternatives(study.fmt(c.snr_db) for c in CELLS),
    "estimator": _alternatives(RUN_ESTIMATORS),
    "shard": _alternatives(str(s) for s in SHARDS),
}

# ---- paths -----------------------------------------------------------------------------

DATA = "results/data"
PATHS = {
    "roads": "road~{road}/shard~{shard}",
    "truth": "road~{road}/speed~{speed}/shard~{shard}",
    "responses": "road~{road}/param~{param}/var~{var}/speed~{speed}/shard~{shard}",
    "noisy": "road~{road}/param~{param}/var~{var}/speed~{speed}/snr~{snr}/shard~{shard}",
    "estimates": "road~{road}/param~{param}/var~{var}/speed~{speed}/snr~{snr}/estimator~{estimator}/shard~{shard}",
}
PATHS["errors"] = PATHS["examples"] = PATHS["estimates"]


def data(stage):
    """The Parquet artifact of a stage, as a wildcard pattern."""
    return f"{DATA}/{stage}/{PATHS[stage]}.parquet"


def log(stage):
    return f"results/logs/{stage}/{PATHS[stage]}.log"


def bench(stage):
    return f"results/benchmarks/{stage}/{PATHS[stage]}.tsv"


def cell_wildcards(cell, **extra):
    return {**cell.wildcards(), **extra}


def all_errors():
    """Every errors shard of the study."""
    return [
        data("errors").format(**cell_wildcards(c, estimator=e, shard=s))
        for c in CELLS
        for e in ESTIMATORS
        for s in SHARDS
    ]


def cell_of(w):
    return study.Cell(
        w.road,
        w.param,
        study.to_float(w.var),
        study.to_float(w.speed),
        study.to_float(w.snr),
    )


class Wildcards(dict):
    """A dict that also answers attribute access, like Snakemake's wildcards."""

    __getattr__ = dict.__getitem__


# ---- the library sources each stage imports --------------------------------------------

LIB = SCRIPTS / "roadest"
_NO_FOLLOW = {"roadest", "roadest.estimators._modules"}  # aggregators: file only


def _module_path(mod):
    rel = Path(*mod.split("."))
    for cand in (SCRIPTS / rel.with_suffix(".py"), SCRIPTS / rel / "__init__.py"):
        if cand.exists():
            return cand
    return None


def _imports_of(mod, path):
    """roadest modules imported by module ``mod`` (its file ``path``), from its AST."""
    is_pkg = path.name == "__init__.py"
    package = mod if is_pkg else mod.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "roadest"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            if base.split(".")[0] != "roadest":
                continue
            found.add(base)
            for a in node.names:
                if _module_path(f"{base}.{a.name}") is not None:
                    found.add(f"{base}.{a.name}")
    return found


def lib_closure(*modules):
    """Source files (relative to the workdir) of ``modules`` and every roadest module they
    import, transitively, with their packages' ``__init__.py``. The package aggregators
    (``roadest/__init__.py``, ``estimators/_modules.py``) are listed but not followed.
    """
    seen, todo, files = set(), list(modules), set()
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        seen.add(mod)
        path = _module_path(mod)
        if path is None:
            raise WorkflowError(f"library module {mod} not found under {SCRIPTS}")
        files.add(path)
        parts = mod.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]
        if mod not in _NO_FOLLOW:
            todo += sorted(_imports_of(mod, path))
    base = Path(workflow.basedir)
    return sorted(str(f.relative_to(base)) for f in files)


def _estimator_module(name):
    from roadest import estimators

    return estimators.get(name).module


STAGE_MODULES = {
    "roads": ("roadest.io", "roadest.study", "roadest.iso8608"),
    "responses": ("roadest.io", "roadest.study", "roadest.vehicle"),
    "truth": (
        "roadest.io",
        "roadest.study",
        "roadest.vehicle",
        "roadest.iso8608",
        "roadest.iri",
    ),
    "noisy": ("roadest.io", "roadest.study", "roadest.noise"),
    "errors_table": ("roadest.io",),
    "tables": ("roadest.io", "roadest.report"),
    "figures": ("roadest.io", "roadest.report"),
}
_SOURCES = {stage: lib_closure(*mods) for stage, mods in STAGE_MODULES.items()}
_EST_SOURCES = {
    e: lib_closure(  # the estimator, and the metrics it is scored with
        "roadest.io",
        "roadest.study",
        "roadest.vehicle",
        "roadest.metrics",
        "roadest.iso8608",
        "roadest.iri",
        _estimator_module(e),
    )
    for e in RUN_ESTIMATORS
}


def lib_sources(stage):
    """Library files a stage imports (an input function for the estimates stage)."""
    if stage == "estimates":
        return lambda w: _EST_SOURCES[w.estimator]
    return _SOURCES[stage]


# ---- the settings each stage depends on (params: changing one re-runs the stage) --------


def _canonical(value):
    """Dicts with sorted keys, at every level: Snakemake compares params by their text, and
    a config's key order (e.g. of nominal_car) must not re-run anything."""
    if isinstance(value, dict):
        return {k: _canonical(value[k]) for k in sorted(value)}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return value


def _with_hash(stage, settings, upstream=None):
    settings = _canonical(dict(settings))
    settings["upstream_hash"] = upstream
    settings["hash"] = study.digest(stage, settings)
    return settings


def _shard(shard):
    start, stop = study.shard_range(
        int(shard), config["n_samples"], config["shard_size"]
    )
    return {"shard": int(shard), "sample_start": start, "sample_stop": stop}


# Settings are pure functions of the wildcards; cache them (the DAG asks for each many times).
@functools.lru_cache(maxsize=None)
def _roads(road, shard):
    return _with_hash(
        "roads",
        {
            "road_class": road,
            "seed": config["seed"],
            "method": config["road_method"],
            "dx_m": config["dx_m"],
            "length_m": config["road_length_m"] + 2 * config["margin_m"],
            "taper_m": config["taper_m"],
            **_shard(shard),
        },
    )


@functools.lru_cache(maxsize=None)
def _responses(road, param, var, speed, shard):
    return _with_hash(
        "responses",
        {
            "road_class": road,
            "param": param,
            "var_pct": study.to_float(var),
            "speed_kmh": study.to_float(speed),
            "seed": config["seed"],
            "distribution": config["distribution"],
            "nominal_car": dict(config["nominal_car"]),
            "dt": config["dt"],
            "dx_m": config["dx_m"],
            "sensors": SENSORS,
            **_shard(shard),
        },
        _roads(road, shard)["hash"],
    )


@functools.lru_cache(maxsize=None)
def _truth(road, speed, shard):
    return _with_hash(
        "truth",
        {
            "road_class": road,
            "speed_kmh": study.to_float(speed),
            "dt": config["dt"],
            "dx_m": config["dx_m"],
            "band_cycles_per_m": list(config["band_cycles_per_m"]),
            "margin_m": config["margin_m"],
            **_shard(shard),
        },
        _roads(road, shard)["hash"],
    )


@functools.lru_cache(maxsize=None)
def _noisy(road, param, var, speed, snr, shard):
    up = _responses(road, param, var, speed, shard)
    keep = ("road_class", "param", "var_pct", "speed_kmh", "dt", "seed")
    return _with_hash(
        "noisy",
        {
            **{k: up[k] for k in keep},
            "snr_db": study.to_float(snr),
            "sensors": SENSORS,
            **_shard(shard),
        },
        up["hash"],
    )


@functools.lru_cache(maxsize=None)
def _estimates(road, param, var, speed, snr, estimator, shard):
    from roadest import estimators

    up = _noisy(road, param, var, speed, snr, shard)
    keep = ("road_class", "param", "var_pct", "speed_kmh", "snr_db", "dt")
    return _with_hash(
        "estimates",
        {
            **{k: up[k] for k in keep},
            "estimator": estimator,
            "oracle": estimators.is_oracle(estimator),
            "sensors": SENSORS,
            "nominal_car": dict(config["nominal_car"]),
            "responses_hash": _responses(road, param, var, speed, shard)["hash"],
            **_shard(shard),
        },
        up["hash"],
    )


@functools.lru_cache(maxsize=None)
def _errors(road, param, var, speed, snr, estimator, shard):
    up = _estimates(road, param, var, speed, snr, estimator, shard)
    keep = ("road_class", "param", "var_pct", "speed_kmh", "snr_db", "dt")
    keep += ("estimator", "oracle", "responses_hash")
    return _with_hash(
        "errors",
        {
            **{k: up[k] for k in keep},
            "sensors_label": SENSORS_LABEL,
            "band_cycles_per_m": list(config["band_cycles_per_m"]),
            "margin_m": config["margin_m"],
            "truth_hash": _truth(road, speed, shard)["hash"],
            **_shard(shard),
        },
        up["hash"],
    )


def roads_settings(w):
    return _roads(w.road, w.shard)


def responses_settings(w):
    return _responses(w.road, w.param, w.var, w.speed, w.shard)


def truth_settings(w):
    return _truth(w.road, w.speed, w.shard)


def noisy_settings(w):
    return _noisy(w.road, w.param, w.var, w.speed, w.snr, w.shard)


def estimates_settings(w):
    return _estimates(w.road, w.param, w.var, w.speed, w.snr, w.estimator, w.shard)


def _fit_source(w):
    """The estimator whose fits this job's estimator reuses (``fit_from``), or None."""
    from roadest import estimators

    return estimators.get(w.estimator).fit_from


def fit_settings(w):
    """Settings of the estimates whose fits this estimator reuses (empty if none)."""
    src = _fit_source(w)
    return (
        {}
        if src is None
        else _estimates(w.road, w.param, w.var, w.speed, w.snr, src, w.shard)
    )


def errors_settings(w):
    return _errors(w.road, w.param, w.var, w.speed, w.snr, w.estimator, w.shard)


def reused_fits(w):
    """The estimates artifact of the estimator whose fits this one reuses (``fit_from``, e.g.
    ica's for ica_oracle), or nothing."""
    src = _fit_source(w)
    return (
        []
        if src is None
        else data("estimates").format(**{**dict(w.items()), "estimator": src})
    )


def observed(w):
    """What the vehicle records in a cell: the noisy signals, or for a clean cell
    (snr~inf) the responses themselves (no copy is stored, and no noisy job runs)."""
    stage = "responses" if study.to_float(w.snr) == math.inf else "noisy"
    return data(stage).format(**dict(w.items()))


def figure_inputs():
    """Shard 0 of the figure cell for every road class: roads, true road, observed signals,
    and each estimator's first estimate (examples)."""
    fc = config["figure_cell"]
    out = {"errors": "results/tables/errors.parquet"}
    for road in CLASSES:
        cell = study.Cell(
            road,
            fc["param"],
            study.to_float(fc["var_pct"]),
            study.to_float(fc["speed_kmh"]),
            study.to_float(fc["snr_db"]),
        )
        w = cell_wildcards(cell, shard=0)
        out[f"roads_{road}"] = data("roads").format(**w)
        out[f"truth_{road}"] = data("truth").format(**w)
        out[f"observed_{road}"] = observed(Wildcards(w))
        for e in ESTIMATORS:
            out[f"examples_{road}_{e}"] = data("examples").format(**w, estimator=e)
    return out
