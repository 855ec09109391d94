"""Snakemake adapter of the estimates stage: every estimator of the study on one shard of a
cell, in one job (:func:`roadest.pipeline.estimation.estimate_shard`).

Each estimator's results are three artifacts: the errors shard (one row per sample,
``roadest.io.ERRORS_COLUMNS``), the estimates (every sample's flag, convergence and
diagnostics ``info_*``, and the CPU of the estimator, ``compute_cpu_s``, and of its scoring,
``scoring_cpu_s``, without the road series) and the examples (the first sample's estimated
road, for the figures). They are ``update()`` outputs: an estimator whose three artifacts
already carry the digests it would write now is not run again. The job's timings file holds
the CPU of reading, the true road's band-pass, estimating, scoring and writing.
"""

import os
import sys

import numpy as np
import scipy.signal  # noqa: F401  scoring's band-pass: loaded with the job, not in its first block

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # this checkout's library first
import _adapter  # noqa: E402
from roadest import estimators, io  # noqa: E402
from roadest.pipeline import estimation, jobs, simulation  # noqa: E402


def read(snakemake, job, todo, paths):
    """The observed signals the estimators to run read (float32 views), the true road, the
    samples, the true cars, the true road's summary and the stored fits they reuse."""
    p, i, n = snakemake.params, snakemake.input, job.samples.n
    clean = i.observed == i.responses  # a clean cell with the ideal recorder
    used = tuple(k for k in job.sensors if any(k in estimators.get(e).uses for e in todo))
    keys, stage = ("dt", "speed_kmh"), "responses" if clean else "noisy"
    obs = _adapter.read_upstream(
        i.observed,
        p.observed,
        n,
        stage,
        keys + (() if clean else ("snr_db",)),
        series=used,
        only=True,
    )
    resp = obs if clean else _adapter.read_upstream(i.responses, p.responses, n, stage="responses", keys=("speed_kmh",), only=True)  # fmt: skip
    keys += ("band_cycles_per_m", "margin_m")
    truth = _adapter.read_upstream(i.truth, p.truth, n, "truth", keys, series=("road",), only=True)
    fits = {  # the fits an estimator to run reuses, from one that is up to date
        src: io.read_artifact(paths[src]["estimates"], n, {"config_hash": p.settings[src]["hash"]})
        for src in {estimators.get(e).fit_from for e in todo} - {None, *todo}
    }
    arts = [obs, resp, truth, *fits.values()]
    if any(not np.array_equal(a.columns()["sample"], obs.columns()["sample"]) for a in arts):
        raise ValueError(f"{i.observed}, {i.responses}, {i.truth}: not the same samples")
    observed = {k: obs.series(k, np.float32) for k in used}
    fits = {k: estimation.stored_fits(a.columns()) for k, a in fits.items()}
    return observed, truth.series("road", np.float32), obs.columns(), resp.columns(), truth.columns(), fits  # fmt: skip


def main(snakemake):
    p, out = snakemake.params, snakemake.output
    files = zip(p.estimators, out.errors, out.estimates, out.examples)
    paths = {e: {"errors": a, "estimates": b, "examples": c} for e, a, b, c in files}
    job = jobs.EstimatesJob.of(p.settings, p.errors)
    with _adapter.logged(snakemake, "estimates") as log:
        todo = estimation.to_estimate(paths, p.settings, p.errors)
        log.info("to estimate: %s; up to date: %s", todo, [e for e in paths if e not in todo])
        if not todo:
            return
        with log.part("reading"):
            observed, true, samples, cars, truth, fits = read(snakemake, job, todo, paths)
        refs = None
        if any(estimators.get(e).reference for e in todo):
            rjob = jobs.ResponsesJob.of(p.responses)
            clean = snakemake.input.observed == snakemake.input.responses
            rec = {} if clean else dict(jobs.NoisyJob.of(p.observed).recorder)
            idx = samples["sample"]

            def refs(rows):
                return simulation.references(rjob, rec, job.cell.snr_db, idx[rows])

        results, cpu = estimation.estimate_shard(
            job, todo, observed, true, samples, truth, fits, refs
        )
        log.parts |= cpu
        with log.part("writing"):
            for e, r in results.items():
                arts = estimation.artifacts(job, e, r, p.settings[e], p.errors[e], cars, truth)
                for kind, (columns, meta, series) in arts.items():
                    io.write_artifact(columns, paths[e][kind], meta, series=series)
                mean = np.nanmean(arts["errors"][0]["relative_error"])
                log.info("%s on %d samples: %d flagged; mean relative_error %.3f %%; %.2f CPU s", e, job.samples.n, r.columns["flag"].sum(), mean, r.compute_cpu_s)  # fmt: skip
        c = log.parts
        log.info("CPU s: reading %.3f, the true road's band-pass %.3f, estimating %.3f, scoring %.3f, writing %.3f", c["reading"], c["truth_bandpass"], c["estimating"], c["scoring"], c["writing"])  # fmt: skip


main(snakemake)  # noqa: F821
