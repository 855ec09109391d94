# The workflow's shared part: the checked config, the study's cells, wildcards, paths and
# input functions. The config's checks, the study's layout and each stage's settings and
# digest live in the library (roadest.config, roadest.study), where the command line and
# the tests use them too; the library sources each stage runs are found in this checkout's
# files by roadest.study.sources.

import atexit
import os
import re
import sys
from pathlib import Path

import roadest

ROOT = str(
    Path(workflow.basedir).resolve()
)  # the checkout: its library files are the sources
_LIBRARY = Path(ROOT, "scripts", "roadest")
if Path(roadest.__file__).resolve().parent != _LIBRARY:
    sys.exit(
        f"roadest is imported from {Path(roadest.__file__).parent}, not this checkout's"
        f" {_LIBRARY}: install the checkout (make .venv/.installed) or run with"
        f" PYTHONPATH={_LIBRARY.parent}"
    )

import roadest.config  # noqa: E402
import roadest.estimators  # noqa: E402
import roadest.study.conditions  # noqa: E402
import roadest.study.design as design  # noqa: E402
import roadest.study.settings as settings  # noqa: E402
import roadest.study.sources as sources  # noqa: E402

# The sources' import statements, kept between runs: a file is parsed again only when its
# content changes (roadest.study.sources.import_statements). Saved at exit, when the DAG's
# input functions (a half-car condition's responses) have asked for theirs too.
PARSED_IMPORTS = Path(".snakemake", "roadest-imports.json")
sources.load_parsed(PARSED_IMPORTS)
atexit.register(sources.save_parsed, PARSED_IMPORTS)

for _key, _value in design.JOB_ENVIRONMENT.items():  # a user's own settings win
    os.environ.setdefault(_key, _value)

try:
    CFG = roadest.config.validate(config)
except roadest.config.ConfigError as exc:
    sys.exit(f"Config error: {exc}")  # one line, no traceback, before any job runs

CHECKED = CFG.to_dict()  # the checked config as plain data, for the report's rules

# ---- the study -------------------------------------------------------------------------

CELLS = design.cells(CFG)
CLASSES = design.road_classes(CFG)
# the figures' road classes
FIGURE_CLASSES = design.road_classes(CFG, condition="paper")
ESTIMATORS = list(CFG.estimators)
RUN_ESTIMATORS = settings.run_estimators(ESTIMATORS)  # with those whose fits they reuse
# estimators some study adds for some of its cells (extra_estimators): one job each per shard
EXTRA_ESTIMATORS = [
    e for e in roadest.config.extra_estimators(CFG) if e not in RUN_ESTIMATORS
]
SHARDS = list(range(design.n_shards(CFG.n_samples, CFG.shard_size)))


def _alternatives(values):
    return "|".join(re.escape(v) for v in sorted(set(values)))


WILDCARDS = {
    "road": _alternatives(CLASSES),
    "cond": _alternatives(["paper", *(c.condition for c in CELLS)]),
    "param": _alternatives(c.param for c in CELLS),
    "var": _alternatives(design.fmt(c.var_pct) for c in CELLS),
    "speed": _alternatives(design.fmt(c.speed_kmh) for c in CELLS),
    "snr": _alternatives(design.fmt(c.snr_db) for c in CELLS),
    "estimator": _alternatives(RUN_ESTIMATORS + EXTRA_ESTIMATORS),
    "shard": _alternatives(str(s) for s in SHARDS),
}

# ---- paths -----------------------------------------------------------------------------

DATA = "results/data"
PATHS = {
    "roads": "road~{road}/cond~{cond}/shard~{shard}",
    "truth": "road~{road}/cond~{cond}/speed~{speed}/shard~{shard}",
    "responses": "road~{road}/cond~{cond}/param~{param}/var~{var}/speed~{speed}/shard~{shard}",
    "noisy": "road~{road}/cond~{cond}/param~{param}/var~{var}/speed~{speed}/snr~{snr}/shard~{shard}",
    "estimates": "road~{road}/cond~{cond}/param~{param}/var~{var}/speed~{speed}/snr~{snr}/estimator~{estimator}/shard~{shard}",
}
PATHS["errors"] = PATHS["examples"] = PATHS["estimates"]
JOB_PATHS = {
    **PATHS,
    "estimates": PATHS["estimates"].replace("estimator~{estimator}/", ""),
}
"""The path of each stage's jobs (their logs and benchmarks): one estimates job per cell's
shard runs and scores every estimator."""


def data(stage):
    """The Parquet artifact of a stage, as a wildcard pattern."""
    return f"{DATA}/{stage}/{PATHS[stage]}.parquet"


def log(stage):
    return f"results/logs/{stage}/{JOB_PATHS[stage]}.log"


def bench(stage):
    return f"results/benchmarks/{stage}/{JOB_PATHS[stage]}.tsv"


def per_estimator(stage):
    """A stage's artifact of every estimator the study runs, for one cell's shard: outputs
    of the one job that runs them all, updated in place (see rule estimates)."""
    return [
        update(p)
        for p in expand(data(stage), estimator=RUN_ESTIMATORS, allow_missing=True)
    ]


def all_errors():
    """Every errors shard of the study."""
    return [
        data("errors").format(**c.wildcards(), estimator=e, shard=s)
        for c in CELLS
        for e in design.cell_estimators(CFG, c)
        for s in SHARDS
    ]


def all_errors_keys():
    """What the metadata of each shard of :func:`all_errors` must hold (same order): its
    cell, estimator and shard."""
    return [
        {
            "road_class": c.road_class,
            "condition": c.condition,
            "param": c.param,
            "var_pct": c.var_pct,
            "speed_kmh": c.speed_kmh,
            "snr_db": c.snr_db,
            "estimator": e,
            "shard": s,
        }
        for c in CELLS
        for e in design.cell_estimators(CFG, c)
        for s in SHARDS
    ]


# ---- input functions -------------------------------------------------------------------


def estimator_modules(names):
    """The modules of some estimators, and the calibration drives' for those that take them
    (what an estimates job runs beyond its adapter)."""
    mods = set()
    for e in names:
        est = roadest.estimators.info(e)
        mods |= {est.module} | ({design.REFERENCES_MODULE} if est.reference else set())
    return tuple(sorted(mods))


def lib_sources(stage):
    """The library files a stage runs (for the estimates stage, every estimator's)."""
    if stage in ("estimates", "estimates_extra"):
        names = RUN_ESTIMATORS if stage == "estimates" else EXTRA_ESTIMATORS
        return sources.stage_sources(ROOT, "estimates", estimator_modules(names))
    return sources.stage_sources(ROOT, stage)


def responses_sources(w):
    """The library files a responses job runs: its stage's, and its condition's vehicle
    model's module (the half-car's) if it names one."""
    spec = roadest.study.conditions.spec_of(CFG.get("conditions"), w.cond)
    model = roadest.study.conditions.model_module(spec.get("car"))
    return sources.stage_sources(ROOT, "responses", (model,) if model else ())


SCORING_CODE = sources.part_code(ROOT, "scoring")  # the scoring's source files' digest


def estimator_code(estimator):
    """The digest of the files an estimator's estimates run: the estimating part of its
    stage and its own modules."""
    return sources.part_code(ROOT, "estimating", estimator_modules([estimator]))


def upstream(stage, w):
    """The artifact of an upstream ``stage`` a job reads: its path with the job's condition
    as that stage shares it (a condition that changes only the car reads the paper's roads).
    """
    cond = settings.stage_condition(CFG, w.cond, stage)
    return data(stage).format(**{**keys(w), "cond": cond})


def cell_keys(w):
    """A job's cell: (road, condition, param, var, speed, snr), as the settings take it."""
    return (w.road, w.cond, w.param, w.var, w.speed, w.snr)


def roads_settings(w):
    return settings.roads_settings(CFG, w.road, w.cond, w.shard)


def responses_settings(w):
    # (no SNR in its wildcards)
    keys_ = (w.road, w.cond, w.param, w.var, w.speed, w.shard)
    return settings.responses_settings(CFG, *keys_)


def truth_settings(w):
    return settings.truth_settings(CFG, w.road, w.cond, w.speed, w.shard)


def noisy_settings(w):
    return settings.noisy_settings(CFG, *cell_keys(w), w.shard)


def observed_settings(w):
    return settings.observed_settings(CFG, *cell_keys(w), w.shard)


def estimates_settings(w, estimator):
    code = estimator_code(estimator)  # its source files' digest
    return settings.estimates_settings(CFG, *cell_keys(w), estimator, w.shard, code)


def errors_settings(w, estimator):
    code = estimator_code(estimator)
    return settings.errors_settings(
        CFG, *cell_keys(w), estimator, w.shard, code, SCORING_CODE
    )


def measured_profile(w):
    """The measured profile file a roads job reads, if its condition drives one."""
    spec = CFG.conditions.get(w.cond, {}).get("road", {})
    return [spec["profile"]] if "profile" in spec else []


def observed(w):
    """What the vehicle records in a cell: its noisy signals (noise, and the condition's
    recorder), or for a clean cell with the ideal recorder the responses themselves (no
    copy is stored, and no noisy job runs)."""
    if settings.observes_responses(CFG, w.cond, w.snr):
        return upstream("responses", w)
    return data("noisy").format(**keys(w))


def figure_inputs():
    """Shard 0 of the figure cell for every road class: roads, true road, observed signals,
    and each estimator's first estimate (examples)."""
    out = {"errors": "results/tables/errors.parquet"}
    for road in FIGURE_CLASSES:
        w = {**design.figure_cell(CFG, road).wildcards(), "shard": 0}
        out[f"roads_{road}"] = data("roads").format(**w)  # the paper's condition
        out[f"truth_{road}"] = data("truth").format(**w)
        out[f"observed_{road}"] = observed(Wildcards(w))
        for e in ESTIMATORS:
            out[f"examples_{road}_{e}"] = data("examples").format(**w, estimator=e)
    return out


def keys(w):
    """A job's wildcards as a dict."""
    return dict(w.items())


class Wildcards(dict):
    """A dict that also answers attribute access, like Snakemake's wildcards."""

    __getattr__ = dict.__getitem__
