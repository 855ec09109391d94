"""Snakemake adapter of the responses stage: clean quarter-car responses on the time grid
(the true vehicles and the configured sensors; the road itself is in the truth stage, one
copy per class and speed), :func:`roadest.study.simulation.responses`."""

import numpy as np

from roadest import artifact_files, units
from roadest.study import adapter as _adapter
from roadest.study import jobs, simulation


def main(snakemake):
    s = snakemake.params.settings
    job = jobs.ResponsesJob.of(s)
    with _adapter.logged(snakemake, "responses") as log:
        roads = _adapter.read_roads(snakemake, job.samples.n)
        samples = roads.columns()["sample"]
        car, bounded = simulation.true_cars(job, samples)
        series = simulation.responses(job, car, roads.series("road", np.float32), samples)
        frame = {"sample": samples, "shard": np.full(job.samples.n, job.samples.shard, np.int64)}
        frame |= {k: np.asarray(getattr(car, k), float) for k in ("m1", "k1", "c1")}
        frame["bounded"] = bounded
        units_ = {**units.SENSOR_UNITS, "m1": "kg", "k1": "N/m", "c1": "N s/m"}
        meta = {**s, "stage": "responses", "config_hash": s["hash"], "speed_ms": job.speed}
        meta |= {"dx_time_m": job.speed * job.dt, "units": units_}
        artifact_files.write_artifact(frame, snakemake.output[0], meta, series=series)
        steps = next(iter(series.values())).shape[-1]
        log.info("%d responses of %d steps; %d bounded draws", len(samples), steps, bounded.sum())


_adapter.run(main, snakemake)  # noqa: F821
