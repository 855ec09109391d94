"""Snakemake adapter of the survey's profile stage: one drive's estimated profile with positions
(:func:`roadest.survey.stages`)."""

from roadest.survey import stages


def main(s) -> None:
    with stages.logged(s.log[0]):
        stages.profile(
            s.input.drive, s.params.calibration, s.output[0], s.wildcards.drive, s.params.car
        )


if __name__ == "__main__":
    main(snakemake)  # noqa: F821 (Snakemake defines it in a script)
