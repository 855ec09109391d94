"""Snakemake adapter of the estimates stage: every estimator of the study on one shard of a
cell, in one job (:func:`roadest.study.estimation.estimate_shard`).

Each estimator's results are two artifacts: the estimates (every sample's estimated road,
float32, with its flag, convergence and diagnostics ``info_*``, and the CPU of the
estimator, ``compute_cpu_s``) and the examples (the first sample's estimated road, for the
figures); the errors stage scores them. They are ``update()`` outputs: an estimator whose
artifacts already carry the digest it would write now is not run again. The job's timings
file holds the CPU of reading, estimating and writing.
"""

from roadest import artifact_files
from roadest.study import adapter as _adapter
from roadest.study import estimation, jobs


def main(snakemake):
    p, out = snakemake.params, snakemake.output
    files = zip(p.estimators, out.estimates, out.examples)
    paths = {e: {"estimates": a, "examples": b} for e, a, b in files}
    job = jobs.EstimatesJob.of(p.settings)
    with _adapter.logged(snakemake, "estimates") as log:
        todo = estimation.to_estimate(paths, p.settings)
        log.info("to estimate: %s; up to date: %s", todo, [e for e in paths if e not in todo])
        if not todo:
            return
        with log.part("reading"):
            i = snakemake.input
            inputs = {"observed": i.observed, "truth": i.truth}
            upstream = {"observed": p.observed, "truth": p.truth}
            read = estimation.read_inputs(job, todo, inputs, upstream, p.settings, paths)
            observed, true, samples, fits = read
        noisy = None if p.clean else p.observed
        refs = estimation.reference_drives(job, todo, p.responses, noisy)
        results, cpu = estimation.estimate_shard(job, todo, observed, true, samples, fits, refs)
        log.parts |= cpu
        with log.part("writing"):
            for e, r in results.items():
                for kind, (columns, meta, series) in estimation.artifacts(
                    e, r, p.settings[e]
                ).items():
                    artifact_files.write_artifact(columns, paths[e][kind], meta, series=series)
                log.info("%s on %d samples: %d flagged; %.2f CPU s", e, job.samples.n, r.columns["flag"].sum(), r.compute_cpu_s)  # fmt: skip
        c = log.parts
        log.info("CPU s: reading %.3f, estimating %.3f, writing %.3f", c["reading"], c["estimating"], c["writing"])  # fmt: skip


main(snakemake)  # noqa: F821
