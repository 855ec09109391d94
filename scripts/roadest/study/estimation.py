"""The estimation of one cell's shard: every estimator in turn on blocks of samples, each
block shown to every estimator once (an oracle also gets the true road), fits reused between
estimators (``fit_from``), a failing block retried sample by sample and a failing sample
flagged, every estimate scored against the true road, and the CPU time of each part."""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from .. import estimators, metrics
from .design import block_rows
from .jobs import EstimatesJob

LOG = logging.getLogger("roadest.study")
FAILURES = (ArithmeticError, np.linalg.LinAlgError, RuntimeError, ValueError)
"""What an estimator may raise on a sample it cannot estimate (the sample is then flagged)."""
PARTS = ("truth_bandpass", "estimating", "scoring")
"""The parts of :func:`estimate_shard` whose CPU time it measures, s."""


@dataclasses.dataclass
class EstimatorResult:
    """One estimator's results on a shard.

    Attributes
    ----------
    columns : dict
        The estimates artifact's columns (:func:`estimates_columns`): sample, shard, flag,
        converged and every numeric per-sample diagnostic as ``info_<name>``.
    example : ndarray
        The first sample's estimated road, ``(1, steps)``, m.
    scores : dict
        :func:`roadest.metrics.sample_errors` of every sample.
    compute_cpu_s, scoring_cpu_s : float
        CPU time of the estimator, and of its scoring, s.
    """

    columns: dict
    example: np.ndarray
    scores: dict
    compute_cpu_s: float
    scoring_cpu_s: float


def estimate_block(
    name: str, observed, dt: float, speed: float, car, truth, fit=None, reference=None
):
    """``estimators.estimate_with_info`` on a block of samples (``fit``: another estimator's
    per-sample fits to reuse, or None); a block that raises is retried sample by sample, and
    a sample that still raises is flagged (zero road, not converged).

    Returns
    -------
    road : ndarray
        ``(samples, steps)``, m.
    info : dict
        The estimator's per-sample info (``flag`` and ``converged`` at least).
    """
    opt = {} if fit is None else {"fit": fit}
    if reference is not None:
        opt["reference"] = reference
    try:
        return estimators.estimate_with_info(name, observed, dt, speed, car, truth, **opt)
    except FAILURES as exc:
        LOG.warning("block failed (%s: %s); retrying sample by sample", type(exc).__name__, exc)
    n, length = next(iter(observed.values())).shape
    road = np.zeros((n, length))
    info = {"flag": np.ones(n, bool), "converged": np.zeros(n, bool)}
    for j in range(n):
        one = slice(j, j + 1)
        opt = {} if fit is None else {"fit": {k: v[one] for k, v in fit.items()}}
        if reference is not None:
            opt["reference"] = {k: v[one] for k, v in reference.items()}
        try:
            r, inf = estimators.estimate_with_info(
                name, {k: v[one] for k, v in observed.items()}, dt, speed, car,
                None if truth is None else truth[one], **opt,
            )  # fmt: skip
        except FAILURES as exc:
            LOG.warning("sample row %d of the block failed (%s: %s): flagged", j, type(exc).__name__, exc)  # fmt: skip
            continue
        road[j] = r[0]
        info["flag"][j] = bool(np.asarray(inf["flag"])[0])
        info["converged"][j] = bool(np.asarray(inf.get("converged", [True]))[0])
    return road, info


def is_diagnostic(key: str, x: np.ndarray) -> bool:
    """An entry of an estimator's ``info`` that is stored as ``info_<key>``: numeric, one value
    per sample, and not the flag or the convergence."""
    return key not in ("flag", "converged") and x.ndim == 1 and x.dtype.kind in "biuf"


def estimates_columns(samples: dict, infos: list[dict]) -> dict:
    """The estimates artifact's columns: sample, shard, flag, converged and every numeric
    per-sample diagnostic as ``info_<name>`` (NaN for a block that failed and has none)."""
    frame = {"sample": samples["sample"], "shard": samples["shard"]}
    for key in ("flag", "converged"):
        frame[key] = np.concatenate([np.asarray(b[key], bool) for b in infos])
    for key in dict.fromkeys(k for b in infos for k in b if k not in ("flag", "converged")):
        blocks = [np.asarray(b.get(key, np.full(len(b["flag"]), np.nan))) for b in infos]
        if all(is_diagnostic(key, x) for x in blocks):
            frame[f"info_{key}"] = np.concatenate(blocks).astype(float)
    return frame


def stored_fits(columns: dict) -> dict:
    """The per-sample fits an estimator's stored results hold (its ``info_*`` columns)."""
    return {k[len("info_") :]: v for k, v in columns.items() if k.startswith("info_")}


def block_fits(info: dict) -> dict:
    """The same fits from an estimator's ``info`` of one block, as they would be stored."""
    arrays = {k: np.asarray(v) for k, v in info.items()}
    return {k: x.astype(float) for k, x in arrays.items() if is_diagnostic(k, x)}


def _fit_for(name: str, rows: slice, fits: dict, infos: dict):
    """The fits estimator ``name`` reuses on a block: stored ones, or this block's."""
    src = estimators.get(name).fit_from
    if src in fits:
        return {k: v[rows] for k, v in fits[src].items()}
    return None if src is None else block_fits(infos[src][-1])


def estimate_shard(
    job: EstimatesJob, todo, observed: dict, true: np.ndarray, samples: dict, truth: dict,
    fits: dict | None = None, references=None,
) -> tuple[dict[str, EstimatorResult], dict[str, float]]:  # fmt: skip
    """Run and score the estimators ``todo`` on one cell's shard.

    Parameters
    ----------
    job : EstimatesJob
        The cell, the nominal car, the grid and the metric's band and margin.
    todo : sequence of str
        Estimators to run, an estimator after the one whose fits it reuses.
    observed : dict
        Sensor -> ``(samples, steps)`` recorded signals (float32 as stored: each block is
        widened to float64 once and shown to every estimator).
    true : ndarray
        The true road on the recorded grid, ``(samples, steps)``, m.
    samples : dict
        ``sample`` and ``shard`` of every row.
    truth : dict
        The truth artifact's ``iri_true``, ``gd_true`` and ``class_true`` per sample.
    fits : dict, optional
        Estimator -> its stored fits (:func:`stored_fits`), for an estimator of ``todo``
        whose ``fit_from`` is up to date and not run again.
    references : callable, optional
        ``references(rows) -> dict``: the calibration drives of the shard's rows
        (:func:`roadest.study.simulation.references`), for the estimators that take them
        (``reference``); made only for those, and their CPU counted in those estimators'.

    Returns
    -------
    results : dict
        Estimator -> :class:`EstimatorResult`.
    cpu : dict
        CPU seconds of each of :data:`PARTS`.
    """
    n, fits = true.shape[0], fits or {}
    dt, speed, band, margin = job.dt, job.speed, job.band, job.margin_m
    w = metrics.central_window(true.shape[-1], dt, speed, margin)
    infos, scores = {e: [] for e in todo}, {e: [] for e in todo}
    example, cpu, scoring = {}, dict.fromkeys(todo, 0.0), dict.fromkeys(todo, 0.0)
    cpu_truth = 0.0
    block = min(estimators.CHUNK, block_rows(true.shape[-1]))
    for i in range(0, n, block):
        rows = slice(i, min(i + block, n))
        true_b = true[rows].astype(np.float64)
        obs_b = {k: v[rows].astype(np.float64) for k, v in observed.items()}
        c0 = time.process_time()
        band_true = metrics.bandpass(true_b, dt, speed, band)[:, w]
        cpu_truth += time.process_time() - c0
        t_b = {k: v[rows] for k, v in truth.items()}
        for e in todo:
            est = estimators.get(e)
            obs_e = {k: v for k, v in obs_b.items() if k in est.uses}
            fit = _fit_for(e, rows, fits, infos)
            c0 = time.process_time()
            ref = references(rows) if est.reference else None
            road, info = estimate_block(
                e, obs_e, dt, speed, job.nominal_car, true_b if est.oracle else None, fit, ref
            )
            c1 = time.process_time()
            cpu[e] += c1 - c0
            with np.errstate(divide="ignore", invalid="ignore"):
                scores[e].append(
                    metrics.sample_errors(
                        true_b, road, dt, speed, band, margin, t_b, band_true=band_true
                    )
                )
            scoring[e] += time.process_time() - c1
            infos[e].append(info)
            example.setdefault(e, road[:1])
    results = {
        e: EstimatorResult(
            estimates_columns(samples, infos[e]),
            example[e],
            {k: np.concatenate([q[k] for q in scores[e]]) for k in scores[e][0]},
            cpu[e],
            scoring[e],
        )
        for e in todo
    }
    parts = {"truth_bandpass": cpu_truth, "estimating": sum(cpu.values())}
    return results, {**parts, "scoring": sum(scoring.values())}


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


def up_to_date(path: str, digest: str) -> bool:
    """True if ``path`` is a complete artifact written with the settings digest ``digest``
    (an estimator whose artifacts all are is not run again)."""
    import os

    from .. import io

    if not os.path.exists(path):
        return False
    try:
        return io.read_meta(path).get("config_hash") == digest
    except ValueError:  # unreadable or foreign: made again
        return False


def errors_columns(
    job: EstimatesJob, name: str, sensors: str, result: EstimatorResult, cars: dict, truth: dict
) -> dict:
    """The errors shard of one estimator (one row per sample, the columns of
    :data:`roadest.io.ERRORS_COLUMNS`): the cell's keys, the estimator's flags, the true
    vehicle (``cars``: the responses' ``bounded``, ``m1``, ``k1``, ``c1``), the true road's
    IRI and class (``truth``) and every metric of ``result``."""
    from .. import io

    est, m, c = result.columns, result.scores, job.cell
    n = len(est["sample"])
    keys = {"road_class": c.road_class, "condition": c.condition, "param": c.param}
    keys |= {"sensors": sensors, "estimator": name}
    numbers = {"var_pct": c.var_pct, "speed_kmh": c.speed_kmh, "snr_db": c.snr_db}
    frame = {
        **{k: np.full(n, v) for k, v in keys.items()},
        **{k: np.full(n, float(v)) for k, v in numbers.items()},
        "oracle": np.full(n, bool(estimators.is_oracle(name))),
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
    return {k: frame[k] for k in io.ERRORS_COLUMNS}


def to_estimate(paths: dict, estimates: dict, errors: dict) -> list[str]:
    """The estimators (in the order of ``paths``) whose artifacts are not all up to date.

    Parameters
    ----------
    paths : dict
        Estimator -> ``{"estimates", "examples", "errors"}`` -> artifact path.
    estimates, errors : dict
        Estimator -> its estimates' and its errors' settings (their ``hash``).
    """
    want = {"estimates": estimates, "examples": estimates, "errors": errors}
    return [
        e
        for e, files in paths.items()
        if not all(up_to_date(files[k], want[k][e]["hash"]) for k in want)
    ]


def artifacts(
    job: EstimatesJob, name: str, result: EstimatorResult, settings: dict, errors: dict,
    cars: dict, truth: dict,
) -> dict[str, tuple[dict, dict, dict | None]]:  # fmt: skip
    """What the estimates job writes of one estimator's results: ``{"estimates",
    "examples", "errors"}`` -> ``(columns, metadata, series)`` for
    :func:`roadest.io.write_artifact` (``settings`` and ``errors``: the estimator's
    estimates and errors settings; ``cars`` and ``truth`` as in :func:`errors_columns`)."""
    units = {"road": "m", "compute_cpu_s": "s", "scoring_cpu_s": "s"}
    meta = {**settings, "stage": "estimates", "config_hash": settings["hash"]}
    meta |= {"compute_cpu_s": result.compute_cpu_s, "scoring_cpu_s": result.scoring_cpu_s}
    meta["units"] = units
    first = {k: v[:1] for k, v in result.columns.items()}
    cols = errors_columns(job, name, errors["sensors_label"], result, cars, truth)
    emeta = {**errors, "stage": "errors", "config_hash": errors["hash"], "units": UNITS}
    return {
        "estimates": (result.columns, meta, None),
        "examples": (first, {**meta, "stage": "examples"}, {"road": result.example}),
        "errors": (cols, emeta, None),
    }


def read_inputs(job: EstimatesJob, todo, inputs, upstream, settings, paths) -> tuple:
    """What the estimates job reads: the observed signals the estimators to run use, the
    true road, and the samples, true cars, true road's summary and stored fits beside them.

    Parameters
    ----------
    job : EstimatesJob
        The job's settings.
    todo : sequence of str
        The estimators to run (:func:`to_estimate`).
    inputs : mapping
        ``observed``, ``responses`` and ``truth`` -> artifact path (``observed`` equal to
        ``responses`` for a clean cell with the ideal recorder).
    upstream : mapping
        The same keys -> the settings of the stage that wrote the artifact (its ``hash``,
        ``sample_start``, ``sample_stop``, ``shard`` and the keys checked here).
    settings : mapping
        Estimator -> its estimates settings (its ``hash``, which a stored fit must carry).
    paths : mapping
        Estimator -> ``{"estimates": path, ...}``, where the fits reused are stored.

    Returns
    -------
    observed : dict
        Sensor -> ``(samples, steps)`` float32 (read-only views).
    true : ndarray
        The true road on the recorded grid, float32, m.
    samples, cars, truth : dict
        The columns of the observed, responses and truth artifacts.
    fits : dict
        Estimator -> :func:`stored_fits` of an up-to-date estimator another one reuses.

    Raises
    ------
    ValueError
        An artifact's metadata does not match its stage's settings, or the artifacts do
        not hold the same samples.
    """
    from .. import io

    n, grid = job.samples.n, ("sample_start", "sample_stop", "shard")

    def read(key, stage, keys, **kw):
        s = upstream[key]
        meta = {"config_hash": s["hash"], **{k: s[k] for k in grid + tuple(keys)}}
        return io.read_artifact(inputs[key], n, meta, stage=stage, only=True, **kw)

    clean = inputs["observed"] == inputs["responses"]  # a clean cell, the ideal recorder
    used = tuple(k for k in job.sensors if any(k in estimators.get(e).uses for e in todo))
    keys, stage = ("dt", "speed_kmh"), "responses" if clean else "noisy"
    obs = read("observed", stage, keys + (() if clean else ("snr_db",)), series=used)
    resp = obs if clean else read("responses", "responses", ("speed_kmh",))
    truth = read("truth", "truth", keys + ("band_cycles_per_m", "margin_m"), series=("road",))
    stored = {  # the fits an estimator to run reuses, from one that is up to date
        src: io.read_artifact(paths[src]["estimates"], n, {"config_hash": settings[src]["hash"]})
        for src in {estimators.get(e).fit_from for e in todo} - {None, *todo}
    }
    sample = obs.columns()["sample"]
    others = (resp, truth, *stored.values())
    if any(not np.array_equal(a.columns()["sample"], sample) for a in others):
        raise ValueError(
            f"{inputs['observed']}, {inputs['responses']}, {inputs['truth']}: not the same samples"
        )
    observed = {k: obs.series(k, np.float32) for k in used}
    fits = {k: stored_fits(a.columns()) for k, a in stored.items()}
    true = truth.series("road", np.float32)
    return observed, true, obs.columns(), resp.columns(), truth.columns(), fits


def reference_drives(job: EstimatesJob, todo, responses: dict, noisy: dict | None):
    """For the estimators to run that take a calibration drive (``Estimator.reference``), a
    function of the block's rows giving each sample's drives over its own reference road
    (:func:`roadest.study.simulation.references`: the sample's own car, the condition's
    logger and the cell's noise); None when none of them does.

    Parameters
    ----------
    job : EstimatesJob
    todo : list of str
        The estimators to run.
    responses : dict
        The responses stage's settings (the car, the road grid, the speed).
    noisy : dict or None
        The noisy stage's settings (the logger), or None for the ideal recorder.
    """
    from . import jobs, simulation

    if not any(estimators.get(e).reference for e in todo):
        return None
    rjob = jobs.ResponsesJob.of(responses)
    recorder = {} if noisy is None else dict(jobs.NoisyJob.of(noisy).recorder)
    index = job.samples.indices()

    def drives(rows: slice) -> dict:
        return simulation.references(rjob, recorder, job.cell.snr_db, index[rows])

    return drives
