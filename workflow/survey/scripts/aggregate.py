"""Snakemake adapter of the survey's aggregate stage: the network table and its maps
(:func:`roadest.survey.stages`)."""

from roadest.survey import stages


def main(s) -> None:
    with stages.logged(s.log[0]):
        stages.network_table(
            s.input.network, list(s.input.matches), "sections", s.params.min_coverage
        )


if __name__ == "__main__":
    main(snakemake)  # noqa: F821 (Snakemake defines it in a script)
