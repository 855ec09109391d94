"""Snakemake adapter of the tables target: Tables 3 to 8 from results/tables/errors.parquet."""

import os

from roadest import artifact_files, report
from roadest.study import adapter as _adapter


def main(snakemake):
    with _adapter.logged(snakemake, "tables") as log:
        art = artifact_files.read_artifact(snakemake.input.errors, stage="errors")
        errors = art.frame()
        errors.attrs["band_cycles_per_m"] = tuple(snakemake.params.band)
        outdir = os.path.dirname(snakemake.output[0])
        written = report.write_tables(
            errors,
            snakemake.params.studies,
            outdir,
            snakemake.params.headline_metric,
            tuple(snakemake.params.band),
            conditions=snakemake.params.conditions,
        )
        _adapter.check_written(snakemake.output, written, "report.write_tables")
        log.info("%d tables from %d rows", len(written), len(errors))


_adapter.run(main, snakemake)  # noqa: F821
