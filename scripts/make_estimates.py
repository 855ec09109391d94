"""Snakemake adapter of the estimates stage: every estimator of the study on one shard of a
cell, estimated and scored in one job (:func:`roadest.study.estimation.estimate_shard`,
:func:`roadest.study.scoring.score_shard`).

Each estimator's results are three artifacts: the estimates (every sample's estimated road,
float32, with its flag, convergence and diagnostics ``info_*``, and the CPU of the
estimator, ``compute_cpu_s``), the examples (the first sample's estimated road, for the
figures) and the errors (one row per sample, ``roadest.artifact_files.ERRORS_COLUMNS``, and
the CPU of its scoring, ``scoring_cpu_s``). They are ``update()`` outputs: an estimator
whose estimates already carry the digest it would write now is not run again, and one whose
errors do too is not scored again (a scoring edit re-scores the stored estimates). The
job's timings file holds the CPU of reading, estimating, scoring and writing.
"""

import numpy as np

from roadest import artifact_files
from roadest.study import adapter as _adapter
from roadest.study import estimation, jobs, scoring


def main(snakemake):
    p, i, out = snakemake.params, snakemake.input, snakemake.output
    files = zip(p.estimators, out.estimates, out.examples, out.errors)
    paths = {e: {"estimates": a, "examples": b, "errors": c} for e, a, b, c in files}
    with _adapter.logged(snakemake, "estimates") as log:
        todo = estimation.to_estimate(paths, p.settings)
        score = scoring.to_score({e: f["errors"] for e, f in paths.items()}, p.scoring, todo)
        log.info("to estimate: %s; to score: %s; up to date: %s", todo, score, [e for e in paths if e not in score])  # fmt: skip
        if not score:
            return
        job = jobs.EstimatesJob.of(p.settings)
        true, results = None, {}
        if todo:
            with log.part("reading"):
                inputs = {"observed": i.observed, "truth": i.truth}
                upstream = {"observed": p.observed, "truth": p.truth}
                read = estimation.read_inputs(job, todo, inputs, upstream, p.settings, paths, true_road=True)  # fmt: skip
                observed, true, samples, fits = read
            noisy = None if p.clean else p.observed
            refs = estimation.reference_drives(job, todo, p.responses, noisy)
            results, cpu = estimation.estimate_shard(job, todo, observed, true, samples, fits, refs)  # fmt: skip
            log.parts |= cpu
            with log.part("writing"):
                for e, r in results.items():
                    for kind, (columns, meta, series) in estimation.artifacts(e, r, p.settings[e]).items():  # fmt: skip
                        artifact_files.write_artifact(columns, paths[e][kind], meta, series=series)
                    log.info("%s on %d samples: %d flagged; %.2f CPU s", e, job.samples.n, r.columns["flag"].sum(), r.compute_cpu_s)  # fmt: skip
        ejob = jobs.ErrorsJob.of(p.scoring)
        with log.part("reading"):
            stored = [e for e in score if e not in results]
            inputs = {"truth": i.truth, "responses": i.responses, "estimates": {e: paths[e]["estimates"] for e in stored}}  # fmt: skip
            upstream = {"truth": p.truth, "responses": p.responses}
            roads, columns, true, cars, truth = scoring.read_inputs(ejob, stored, inputs, upstream, p.settings, true)  # fmt: skip
        roads |= {e: r.road for e, r in results.items()}  # every estimator of score
        columns |= {e: r.columns for e, r in results.items()}
        scores, cpu = scoring.score_shard(ejob, roads, true, truth)
        log.parts |= cpu
        with log.part("writing"):
            for e in score:
                cols, meta = scoring.artifact(ejob, e, p.scoring[e], columns[e], scores[e], cars, truth, cpu[f"scoring_{e}"])  # fmt: skip
                artifact_files.write_artifact(cols, paths[e]["errors"], meta)
                log.info("%s: mean relative_error %.3f %%", e, np.nanmean(cols["relative_error"]))
        c = {k: log.parts.get(k, 0.0) for k in ("reading", "estimating", "scoring", "writing")}
        log.info("CPU s: reading %.3f, estimating %.3f, scoring %.3f, writing %.3f", *c.values())  # fmt: skip


_adapter.run(main, snakemake)  # noqa: F821
