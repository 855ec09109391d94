# The survey's helpers for the rules' inputs.


def profile_inputs(wildcards):
    d = SURVEY.drive(wildcards.drive)
    return {
        "drive": d.path,
        **({"calibration": d.calibration} if d.calibration else {}),
    }
