"""Snakemake adapter of the results target: docs/results.md from results/tables/errors.parquet."""

from roadest import artifact_files
from roadest.report import results
from roadest.study import adapter as _adapter


def main(snakemake):
    with _adapter.logged(snakemake, "results") as log:
        errors = artifact_files.read_artifact(snakemake.input.errors, stage="errors").frame()
        text = results.results_markdown(
            errors,
            snakemake.params.studies,
            snakemake.params.headline_metric,
            snakemake.params.conditions,
        )
        results.write_results(snakemake.output[0], text)
        log.info("%s from %d rows", snakemake.output[0], len(errors))


_adapter.run(main, snakemake)  # noqa: F821
