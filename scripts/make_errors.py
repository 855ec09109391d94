"""Snakemake adapter of the errors stage: every estimator's stored estimates of one shard of
a cell scored against the true road, in one job (:func:`roadest.study.scoring.score_shard`):
per estimator, the errors shard (one row per sample, ``roadest.artifact_files.ERRORS_COLUMNS``, and the
CPU of its scoring, ``scoring_cpu_s``). ``update()`` outputs, as in the estimates stage: an
estimator whose errors already carry the digest they would carry now is not scored again.
"""

import numpy as np
import scipy.signal  # noqa: F401  the band-pass: loaded with the job, not in its first block

from roadest import artifact_files
from roadest.study import adapter as _adapter
from roadest.study import jobs, scoring


def main(snakemake):
    p, i = snakemake.params, snakemake.input
    paths = dict(zip(p.estimators, snakemake.output.errors))
    with _adapter.logged(snakemake, "errors") as log:
        todo = [e for e in paths if not artifact_files.up_to_date(paths[e], p.settings[e]["hash"])]
        log.info("to score: %s; up to date: %s", todo, [e for e in paths if e not in todo])
        if not todo:
            return
        job = jobs.ErrorsJob.of(p.settings)
        with log.part("reading"):
            estimates = dict(zip(p.estimators, i.estimates))
            inputs = {"truth": i.truth, "responses": i.responses, "estimates": estimates}
            upstream = {"truth": p.truth, "responses": p.responses}
            roads, columns, true, cars, truth = scoring.read_inputs(job, todo, inputs, upstream, p.estimates)  # fmt: skip
        scores, cpu = scoring.score_shard(job, roads, true, truth)
        log.parts |= cpu
        with log.part("writing"):
            for e in todo:
                cols, meta = scoring.artifact(job, e, p.settings[e], columns[e], scores[e], cars, truth, cpu[f"scoring_{e}"])  # fmt: skip
                artifact_files.write_artifact(cols, paths[e], meta)
                log.info("%s: mean relative_error %.3f %%", e, np.nanmean(cols["relative_error"]))
        c = log.parts
        log.info("CPU s: reading %.3f, the true road's band-pass %.3f, scoring %.3f, writing %.3f", c["reading"], c["truth_bandpass"], c["scoring"], c["writing"])  # fmt: skip


main(snakemake)  # noqa: F821
