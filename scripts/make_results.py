"""Snakemake adapter of the results target: docs/results.md from results/tables/errors.parquet."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # this checkout's library first
import _adapter  # noqa: E402
from roadest import io  # noqa: E402
from roadest.report import results  # noqa: E402


def main(snakemake):
    with _adapter.logged(snakemake, "results") as log:
        errors = io.read_artifact(snakemake.input.errors, stage="errors").frame()
        text = results.results_markdown(
            errors,
            snakemake.params.studies,
            snakemake.params.headline_metric,
            snakemake.params.conditions,
        )
        results.write_results(snakemake.output[0], text)
        log.info("%s from %d rows", snakemake.output[0], len(errors))


main(snakemake)  # noqa: F821
