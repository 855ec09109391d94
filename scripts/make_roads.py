"""Snakemake adapter of the roads stage: the road profiles of one shard of one class and
condition (:func:`roadest.study.simulation.roads`)."""

import numpy as np

from roadest import artifact_files
from roadest.study import adapter as _adapter
from roadest.study import jobs, simulation


def main(snakemake):
    s = snakemake.params.settings
    job = jobs.RoadsJob.of(s)
    with _adapter.logged(snakemake, "roads") as log:
        samples = job.samples.indices()
        road = simulation.roads(job, samples)
        frame = {"sample": samples, "shard": np.full(samples.size, job.samples.shard, np.int64)}
        meta = {
            **s,
            "stage": "roads",
            "config_hash": s["hash"],
            "units": {"road": "m", "dx_m": "m"},
        }
        artifact_files.write_artifact(frame, snakemake.output[0], meta, series={"road": road})
        log.info("%d profiles of %d points (%s)", *road.shape, job.condition)


_adapter.run(main, snakemake)  # noqa: F821
