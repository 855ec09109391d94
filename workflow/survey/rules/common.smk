# The survey's helpers for the rules' inputs.

from roadest.survey.stages import near_digests


def profile_inputs(wildcards):
    d = SURVEY.drive(wildcards.drive)
    return {
        "drive": d.path,
        **({"calibration": d.calibration} if d.calibration else {}),
    }


def matches_inputs(wildcards):
    profile = f"drives/{wildcards.drive}/profile.parquet"
    if SURVEY.network:
        return {"profile": profile, "network": NETWORK}
    checkpoints.network.get()
    return {"profile": profile, "network": ancient(NETWORK)}


def near_digest(wildcards):
    """The digest of the sections near the drive's track ('' on a given network)."""
    if SURVEY.network:
        return ""
    near = checkpoints.network.get().output[1]
    return near_digests(near).get(wildcards.drive, "")
