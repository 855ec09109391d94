"""Snakemake adapter of the survey's network stage: the network built from the drives' tracks
and each drive's digest of the sections near it (:func:`roadest.survey.stages`)."""

from roadest.survey import stages


def main(s) -> None:
    with stages.logged(s.log[0]):
        stages.built_network(
            list(s.input), s.output[0], s.output[1], s.params.section_m, s.params.tolerance_m
        )


if __name__ == "__main__":
    main(snakemake)  # noqa: F821 (Snakemake defines it in a script)
