"""Snakemake adapter of the truth stage: the true road of one (class, speed) shard on the
recorded time grid, with what every estimator's errors need of it (IRI, fitted Gd(n0), ISO
class), computed once (:func:`roadest.study.simulation.true_roads`)."""

import numpy as np

from roadest import artifact_files
from roadest.study import adapter as _adapter
from roadest.study import jobs, simulation


def main(snakemake):
    s = snakemake.params.settings
    job = jobs.TruthJob.of(s)
    with _adapter.logged(snakemake, "truth") as log:
        roads = _adapter.read_roads(snakemake, job.samples.n)
        road_t, summary = simulation.true_roads(job, roads.series("road", np.float32))
        frame = {
            "sample": roads.columns()["sample"].astype(np.int64),
            "shard": np.full(job.samples.n, job.samples.shard, dtype=np.int64),
            **summary,
        }
        units = {"road": "m", "iri_true": "m/km", "gd_true": "m^3"}
        meta = {**s, "stage": "truth", "config_hash": s["hash"], "units": units}
        artifact_files.write_artifact(frame, snakemake.output[0], meta, series={"road": road_t})
        mean_iri = float(np.mean(summary["iri_true"]))
        log.info("%d true roads of %d steps; mean IRI %.2f m/km", *road_t.shape, mean_iri)


_adapter.run(main, snakemake)  # noqa: F821
