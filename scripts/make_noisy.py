"""Snakemake adapter of the noisy stage: what the cell's logger records of the clean
responses (the condition's recorder; none for the paper's ideal recorder), with white
sensor noise at the cell's SNR (:func:`roadest.study.simulation.recorded`)."""

import numpy as np

from roadest import artifact_files, units
from roadest.study import adapter as _adapter
from roadest.study import jobs, simulation


def main(snakemake):
    s, up = snakemake.params.settings, snakemake.params.responses
    job = jobs.NoisyJob.of(s)
    with _adapter.logged(snakemake, "noisy") as log:
        resp = jobs.read_upstream(
            snakemake.input.responses, up, job.samples.n, "responses", ("dt", "speed_kmh"),
            series=job.sensors, only=True,
        )  # fmt: skip
        cols = resp.columns()
        clean = {k: resp.series(k, np.float32) for k in job.sensors}  # the stored values
        series = simulation.recorded(job, clean, cols["sample"])
        frame = {"sample": cols["sample"], "shard": cols["shard"]}
        meta = {**s, "stage": "noisy", "config_hash": s["hash"], "units": units.SENSOR_UNITS}
        artifact_files.write_artifact(frame, snakemake.output[0], meta, series=series)
        log.info("%d samples, sensors %s at %s dB", job.samples.n, list(job.sensors), s["snr_db"])


_adapter.run(main, snakemake)  # noqa: F821
