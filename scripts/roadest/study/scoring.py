"""The scoring of one cell's shard, in its estimates job: every estimator's estimated roads
(just computed, or stored) against the true road, per sample
(:func:`roadest.metrics.sample_errors`: every metric, IRI and ISO class), the true road's
band-pass computed once per block, and the errors artifact of each estimator."""

from __future__ import annotations

import time

import numpy as np

from .. import artifact_files, metrics
from .design import block_rows
from .jobs import ErrorsJob, read_upstream

UNITS = {
    "relative_error": "%",
    "rms_error": "%",
    "gd_error": "%",
    "iri_true": "m/km",
    "iri_est": "m/km",
    "iri_error": "%",
    "m1": "kg",
    "k1": "N/m",
    "c1": "N s/m",
    "var_pct": "%",
    "speed_kmh": "km/h",
    "snr_db": "dB",
}
"""Units of the errors shard's columns."""


def score_shard(
    job: ErrorsJob, estimates: dict[str, np.ndarray], true: np.ndarray, truth: dict
) -> tuple[dict[str, dict], dict[str, float]]:
    """Score some estimators' estimated roads of one cell's shard against the true road.

    Parameters
    ----------
    job : ErrorsJob
        The cell, the grid and the metric's band and margin.
    estimates : dict
        Estimator -> its estimated roads, ``(samples, steps)``, m (float32 as stored; each
        block is widened to float64).
    true : ndarray
        The true road on the recorded grid, ``(samples, steps)``, m (float32 as stored).
    truth : dict
        The truth artifact's ``iri_true``, ``gd_true`` and ``class_true`` per sample.

    Returns
    -------
    scores : dict
        Estimator -> :func:`roadest.metrics.sample_errors` of every sample.
    cpu : dict
        CPU seconds: ``truth_bandpass``, ``scoring`` and ``scoring_<estimator>``.
    """
    n, dt, speed, band, margin = true.shape[0], job.dt, job.speed, job.band, job.margin_m
    w = metrics.central_window(true.shape[-1], dt, speed, margin)
    parts = {e: [] for e in estimates}
    cpu = {"truth_bandpass": 0.0, **{f"scoring_{e}": 0.0 for e in estimates}}
    for i in range(0, n, block_rows(true.shape[-1])):
        rows = slice(i, min(i + block_rows(true.shape[-1]), n))
        true_b = true[rows].astype(np.float64)
        c0 = time.process_time()
        band_true = metrics.bandpass(true_b, dt, speed, band)[:, w]
        cpu["truth_bandpass"] += time.process_time() - c0
        t_b = {k: v[rows] for k, v in truth.items()}
        for e, road in estimates.items():
            c0 = time.process_time()
            with np.errstate(divide="ignore", invalid="ignore"):
                parts[e].append(
                    metrics.sample_errors(
                        true_b, road[rows].astype(np.float64), dt, speed, band, margin, t_b,
                        band_true=band_true,
                    )
                )  # fmt: skip
            cpu[f"scoring_{e}"] += time.process_time() - c0
    scores = {e: {k: np.concatenate([q[k] for q in p]) for k in p[0]} for e, p in parts.items()}
    cpu["scoring"] = sum(v for k, v in cpu.items() if k.startswith("scoring_"))
    return scores, cpu


def errors_columns(
    job: ErrorsJob, name: str, settings: dict, est: dict, scores: dict, cars: dict, truth: dict
) -> dict:
    """The errors shard of one estimator (one row per sample, the columns of
    :data:`roadest.artifact_files.ERRORS_COLUMNS`): the cell's keys, the estimator's flags (``est``: its
    estimates' columns), the true vehicle (``cars``: the responses' ``bounded``, ``m1``,
    ``k1``, ``c1``), the true road's IRI and class (``truth``) and every metric of
    ``scores``; ``settings``: the estimator's errors settings (its sensors and oracle)."""
    m, c = scores, job.cell
    n = len(est["sample"])
    keys = {"road_class": c.road_class, "condition": c.condition, "param": c.param}
    keys |= {"sensors": settings["sensors_label"], "estimator": name}
    numbers = {"var_pct": c.var_pct, "speed_kmh": c.speed_kmh, "snr_db": c.snr_db}
    frame = {
        **{k: np.full(n, v) for k, v in keys.items()},
        **{k: np.full(n, float(v)) for k, v in numbers.items()},
        "oracle": np.full(n, bool(settings["oracle"])),
        "sample": est["sample"].astype(np.int64),
        "shard": est["shard"].astype(np.int64),
        **{k: np.asarray(m[k], float).reshape(n) for k in metrics.NAMES},
        "flag": est["flag"],
        "converged": est["converged"],
        "bounded": cars["bounded"].astype(bool),
        **{k: cars[k].astype(float) for k in ("m1", "k1", "c1")},
        "iri_true": truth["iri_true"].astype(float),
        "iri_est": m["iri_est"],
        "iri_error": m["iri_error"],
        "class_true": truth["class_true"].astype(str),
        "class_est": np.asarray(m["class_est"]).astype(str),
        "class_hit": np.asarray(m["class_hit"], bool),
    }
    return {k: frame[k] for k in artifact_files.ERRORS_COLUMNS}


def artifact(
    job: ErrorsJob, name: str, settings: dict, est: dict, scores: dict, cars: dict,
    truth: dict, cpu_s: float,
) -> tuple[dict, dict]:  # fmt: skip
    """The errors artifact of one estimator: ``(columns, metadata)`` for
    :func:`roadest.artifact_files.write_artifact` (:func:`errors_columns`; ``cpu_s``: its scoring's CPU)."""
    cols = errors_columns(job, name, settings, est, scores, cars, truth)
    meta = {**settings, "stage": "errors", "config_hash": settings["hash"], "units": UNITS}
    return cols, meta | {"scoring_cpu_s": cpu_s}


def to_score(paths: dict, errors: dict, estimated) -> list[str]:
    """The estimators (in the order of ``paths``) to score: those just estimated
    (``estimated``) and those whose errors are not up to date.

    Parameters
    ----------
    paths : dict
        Estimator -> its errors artifact's path.
    errors : dict
        Estimator -> its errors' settings (their ``hash``).
    estimated : collection of str
        The estimators the job has estimated again.
    """
    return [
        e for e in paths if e in estimated or not artifact_files.up_to_date(paths[e], errors[e]["hash"])
    ]  # fmt: skip


def read_inputs(
    job: ErrorsJob, stored, inputs: dict, upstream: dict, estimates: dict, true=None
) -> tuple:
    """What the scoring reads: the true road with its summary, the true cars, and the stored
    estimates of the estimators it scores without estimating them again.

    Parameters
    ----------
    job : ErrorsJob
    stored : sequence of str
        The estimators whose stored estimates are scored.
    inputs : mapping
        ``truth`` and ``responses`` -> artifact path, and ``estimates`` -> estimator -> path.
    upstream : mapping
        ``truth`` and ``responses`` -> the settings of the stage that wrote the artifact.
    estimates : mapping
        Estimator -> its estimates settings (the ``hash`` its artifact must carry).
    true : ndarray, optional
        The true road, float32, m, when the estimation has read it already (not read again).

    Returns
    -------
    roads : dict
        Estimator of ``stored`` -> its estimated roads, float32, m.
    columns : dict
        Estimator of ``stored`` -> its estimates' columns (sample, shard, flag, converged).
    true : ndarray
        The true road, float32, m.
    cars, truth : dict
        The columns of the responses and truth artifacts.

    Raises
    ------
    ValueError
        An artifact's metadata does not match its settings, or they hold other samples.
    """
    n = job.samples.n

    def read(key, stage, keys, **kw):
        return read_upstream(inputs[key], upstream[key], n, stage, keys, only=True, **kw)

    road = ("road",) if true is None else ()
    truth = read("truth", "truth", ("dt", "speed_kmh", "band_cycles_per_m", "margin_m"), series=road)  # fmt: skip
    resp = read("responses", "responses", ("speed_kmh",))
    arts = {
        e: artifact_files.read_artifact(
            inputs["estimates"][e],
            n,
            {"config_hash": estimates[e]["hash"]},
            stage="estimates",
            series=("road",),
            only=True,
        )  # fmt: skip
        for e in stored
    }
    sample = truth.columns()["sample"]
    if any(not np.array_equal(a.columns()["sample"], sample) for a in (resp, *arts.values())):
        raise ValueError(f"{inputs['truth']}, {inputs['responses']} and the estimates: not the same samples")  # fmt: skip
    roads = {e: a.series("road", np.float32) for e, a in arts.items()}
    columns = {e: a.columns() for e, a in arts.items()}
    true = truth.series("road", np.float32) if true is None else true
    return roads, columns, true, resp.columns(), truth.columns()
