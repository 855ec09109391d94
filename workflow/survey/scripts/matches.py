"""Snakemake adapter of the survey's matches stage: one drive's passes over the sections, per direction
(:func:`roadest.survey.stages`)."""

from roadest.survey import stages


def main(s) -> None:
    with stages.logged(s.log[0]):
        stages.matches(s.input.profile, s.input.network, s.output[0], s.params.tolerance_m)


if __name__ == "__main__":
    main(snakemake)  # noqa: F821 (Snakemake defines it in a script)
