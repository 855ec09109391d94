"""Snakemake adapter of the survey's segments stage: one drive's fixed-length segments
(:func:`roadest.survey.stages`)."""

from roadest.survey import stages


def main(s) -> None:
    with stages.logged(s.log[0]):
        stages.segments(s.input[0], s.output[0], s.params.segment_m)


if __name__ == "__main__":
    main(snakemake)  # noqa: F821 (Snakemake defines it in a script)
