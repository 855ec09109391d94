"""Snakemake adapter of the figures target: the errors table and shard 0 of the figure cell
for every road class (:func:`roadest.report.figures.figure_samples`) drawn by
:func:`roadest.report.write_figures`."""

import os

from roadest import artifact_files, report
from roadest.study import adapter as _adapter


def main(snakemake):
    p = snakemake.params
    with _adapter.logged(snakemake, "figures") as log:
        errors = artifact_files.read_artifact(snakemake.input.errors, stage="errors").frame()
        samples = report.figure_samples(
            snakemake.input, p.classes, p.estimators, p.band, p.margin_m
        )
        outdir = os.path.dirname(snakemake.output[0])
        written = report.write_figures(
            errors, samples, p.studies, outdir, p.headline_metric, tuple(p.band), p.conditions
        )
        _adapter.check_written(snakemake.output, written, "report.write_figures")
        log.info("%d figure files", len(written))


_adapter.run(main, snakemake)  # noqa: F821
