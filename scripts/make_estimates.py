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

import numpy as np
import scipy.signal  # noqa: F401  scoring's band-pass: loaded with the job, not in its first block

from roadest import io
from roadest.study import adapter as _adapter
from roadest.study import estimation, jobs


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
            i = snakemake.input
            inputs = {"observed": i.observed, "responses": i.responses, "truth": i.truth}
            upstream = {"observed": p.observed, "responses": p.responses, "truth": p.truth}
            read = estimation.read_inputs(job, todo, inputs, upstream, p.settings, paths)
            observed, true, samples, cars, truth, fits = read
        clean = i.observed == i.responses  # a clean cell with the ideal recorder
        refs = estimation.reference_drives(job, todo, p.responses, None if clean else p.observed)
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
