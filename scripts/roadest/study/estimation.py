"""The estimation of one cell's shard: every estimator in turn on blocks of samples, each
block shown to every estimator once (an oracle also gets the true road), fits reused between
estimators (``fit_from``), a failing block retried sample by sample and a failing sample
flagged, and the CPU time of each estimator (the same job then scores them,
:mod:`roadest.study.scoring`)."""

from __future__ import annotations

import dataclasses
import importlib
import logging
import time

import numpy as np

from .. import artifact_files, estimators
from .design import REFERENCES_MODULE, block_rows
from .jobs import EstimatesJob, NoisyJob, ResponsesJob, read_upstream

LOG = logging.getLogger("roadest.study")
FAILURES = (ArithmeticError, np.linalg.LinAlgError, RuntimeError, ValueError)
"""What an estimator may raise on a sample it cannot estimate (the sample is then flagged)."""
PARTS = ("estimating",)
"""The parts of :func:`estimate_shard` whose CPU time it measures, s."""
ROAD_DTYPE = np.float32
"""The estimated roads as stored (and as scored)."""


@dataclasses.dataclass
class EstimatorResult:
    """One estimator's results on a shard.

    Attributes
    ----------
    columns : dict
        The estimates artifact's columns (:func:`estimates_columns`): sample, shard, flag,
        converged and every numeric per-sample diagnostic as ``info_<name>``.
    road : ndarray
        Every sample's estimated road, ``(samples, steps)``, m, as stored (:data:`ROAD_DTYPE`).
    compute_cpu_s : float
        CPU time of the estimator, s.
    """

    columns: dict
    road: np.ndarray
    compute_cpu_s: float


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
    job: EstimatesJob, todo, observed: dict, true: np.ndarray | None, samples: dict,
    fits: dict | None = None, references=None,
) -> tuple[dict[str, EstimatorResult], dict[str, float]]:  # fmt: skip
    """Run the estimators ``todo`` on one cell's shard.

    Parameters
    ----------
    job : EstimatesJob
        The cell, the nominal car and the grid.
    todo : sequence of str
        Estimators to run, an estimator after the one whose fits it reuses.
    observed : dict
        Sensor -> ``(samples, steps)`` recorded signals (float32 as stored: each block is
        widened to float64 once and shown to every estimator).
    true : ndarray or None
        The true road on the recorded grid, ``(samples, steps)``, m, for the oracles of
        ``todo`` (None when there is none).
    samples : dict
        ``sample`` and ``shard`` of every row.
    fits : dict, optional
        Estimator -> its stored fits (:func:`stored_fits`), for an estimator of ``todo``
        whose ``fit_from`` is up to date and not run again.
    references : callable, optional
        ``references(rows) -> dict``: the calibration drives of the shard's rows
        (:func:`roadest.study.reference_inputs.references`), for the estimators that take them
        (``reference``); made only for those, and their CPU counted in those estimators'.

    Returns
    -------
    results : dict
        Estimator -> :class:`EstimatorResult`.
    cpu : dict
        CPU seconds of each of :data:`PARTS`.
    """
    first = next(iter(observed.values()))
    n, steps, fits = first.shape[0], first.shape[-1], fits or {}
    dt, speed = job.dt, job.speed
    infos, roads = {e: [] for e in todo}, {e: np.empty((n, steps), ROAD_DTYPE) for e in todo}
    cpu = dict.fromkeys(todo, 0.0)
    block = min(estimators.CHUNK, block_rows(steps))
    for i in range(0, n, block):
        rows = slice(i, min(i + block, n))
        true_b = None if true is None else true[rows].astype(np.float64)
        obs_b = {k: v[rows].astype(np.float64) for k, v in observed.items()}
        for e in todo:
            est = estimators.get(e)
            obs_e = {k: v for k, v in obs_b.items() if k in est.uses}
            fit = _fit_for(e, rows, fits, infos)
            c0 = time.process_time()
            ref = references(rows) if est.reference else None
            road, info = estimate_block(
                e, obs_e, dt, speed, job.nominal_car, true_b if est.oracle else None, fit, ref
            )
            cpu[e] += time.process_time() - c0
            infos[e].append(info)
            roads[e][rows] = road
    results = {
        e: EstimatorResult(estimates_columns(samples, infos[e]), roads[e], cpu[e]) for e in todo
    }
    return results, {"estimating": sum(cpu.values())}


def to_estimate(paths: dict, estimates: dict) -> list[str]:
    """The estimators (in the order of ``paths``) whose artifacts are not all up to date.

    Parameters
    ----------
    paths : dict
        Estimator -> ``{"estimates", "examples"}`` -> artifact path.
    estimates : dict
        Estimator -> its estimates' settings (their ``hash``).
    """
    return [
        e
        for e, files in paths.items()
        if not all(
            artifact_files.up_to_date(files[k], estimates[e]["hash"])
            for k in ("estimates", "examples")
        )
    ]


def artifacts(
    name: str, result: EstimatorResult, settings: dict
) -> dict[str, tuple[dict, dict, dict | None]]:
    """What the estimates job writes of one estimator's results: ``{"estimates",
    "examples"}`` -> ``(columns, metadata, series)`` for :func:`roadest.artifact_files.write_artifact`
    (``settings``: the estimator's estimates settings): every sample's estimated road with
    its flags and diagnostics, and the first sample's alone (for the figures)."""
    meta = {**settings, "stage": "estimates", "config_hash": settings["hash"]}
    meta |= {"compute_cpu_s": result.compute_cpu_s, "units": {"road": "m", "compute_cpu_s": "s"}}
    first = {k: v[:1] for k, v in result.columns.items()}
    return {
        "estimates": (result.columns, meta, {"road": result.road}),
        "examples": (first, {**meta, "stage": "examples"}, {"road": result.road[:1]}),
    }


def read_inputs(
    job: EstimatesJob, todo, inputs, upstream, settings, paths, *, true_road: bool = False
) -> tuple:
    """What the estimates job reads: the observed signals the estimators to run use, the
    true road for the oracles among them (or for the scoring, ``true_road``), the samples
    and the stored fits an estimator reuses.

    Parameters
    ----------
    job : EstimatesJob
        The job's settings.
    todo : sequence of str
        The estimators to run (:func:`to_estimate`).
    inputs : mapping
        ``observed`` and ``truth`` -> artifact path.
    upstream : mapping
        The same keys -> the settings of the stage that wrote the artifact (its ``hash``,
        ``sample_start``, ``sample_stop``, ``shard`` and the keys checked here; ``observed``
        the responses' settings for a clean cell with the ideal recorder, else the noisy).
    settings : mapping
        Estimator -> its estimates settings (its ``hash``, which a stored fit must carry).
    paths : mapping
        Estimator -> ``{"estimates": path, ...}``, where the fits reused are stored.
    true_road : bool
        Read the true road even if no oracle is to run.

    Returns
    -------
    observed : dict
        Sensor -> ``(samples, steps)`` float32 (read-only views).
    true : ndarray or None
        The true road on the recorded grid, float32, m, if an oracle is to run or
        ``true_road``.
    samples : dict
        The observed artifact's columns.
    fits : dict
        Estimator -> :func:`stored_fits` of an up-to-date estimator another one reuses.

    Raises
    ------
    ValueError
        An artifact's metadata does not match its stage's settings, or the artifacts do
        not hold the same samples.
    """
    n = job.samples.n

    def read(key, stage, keys, **kw):
        return read_upstream(inputs[key], upstream[key], n, stage, keys, only=True, **kw)

    clean = "snr_db" not in upstream["observed"]  # the responses: a clean cell, ideal recorder
    used = tuple(k for k in job.sensors if any(k in estimators.get(e).uses for e in todo))
    keys, stage = ("dt", "speed_kmh"), "responses" if clean else "noisy"
    obs = read("observed", stage, keys + (() if clean else ("snr_db",)), series=used)
    road = true_road or any(estimators.get(e).oracle for e in todo)
    truth = read("truth", "truth", keys, series=("road",) if road else ())
    stored = {  # the fits an estimator to run reuses, from one that is up to date
        src: artifact_files.read_artifact(
            paths[src]["estimates"], n, {"config_hash": settings[src]["hash"]}
        )
        for src in {estimators.get(e).fit_from for e in todo} - {None, *todo}
    }
    sample = obs.columns()["sample"]
    if any(not np.array_equal(a.columns()["sample"], sample) for a in (truth, *stored.values())):
        raise ValueError(f"{inputs['observed']}, {inputs['truth']}: not the same samples")
    observed = {k: obs.series(k, np.float32) for k in used}
    fits = {k: stored_fits(a.columns()) for k, a in stored.items()}
    true = truth.series("road", np.float32) if road else None
    return observed, true, obs.columns(), fits


def reference_drives(job: EstimatesJob, todo, responses: dict, noisy: dict | None):
    """For the estimators to run that take a calibration drive (``Estimator.reference``), a
    function of the block's rows giving each sample's drives over its own reference road
    (:func:`roadest.study.reference_inputs.references`: the sample's own car, the condition's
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
    if not any(estimators.get(e).reference for e in todo):
        return None
    references = importlib.import_module(REFERENCES_MODULE)
    rjob = ResponsesJob.of(responses)
    recorder = {} if noisy is None else dict(NoisyJob.of(noisy).recorder)
    index = job.samples.indices()

    def drives(rows: slice) -> dict:
        return references.references(rjob, recorder, job.cell.snr_db, index[rows])

    return drives
