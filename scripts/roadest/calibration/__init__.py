"""Calibrate a car with its phone on a road of known profile or IRI, and survey with it.

:mod:`roadest.calibration.fit` fits a half-car to drives over a reference profile
(:func:`calibrate`), inverts the fitted model (:func:`estimate_profile`) and fits a gain on
the IRI to a reference IRI per section (:func:`calibrate_iri_gain`).
"""

from .fit import (
    BAND_HZ,
    COHERENCE_MIN,
    FIT_FIELDS,
    MIN_SPEED,
    Calibration,
    Drive,
    align,
    bounds,
    calibrate,
    calibrate_iri_gain,
    drive,
    estimate_profile,
    output_band,
    section_iri,
)

__all__ = [
    "BAND_HZ",
    "COHERENCE_MIN",
    "FIT_FIELDS",
    "MIN_SPEED",
    "Calibration",
    "Drive",
    "align",
    "bounds",
    "calibrate",
    "calibrate_iri_gain",
    "drive",
    "estimate_profile",
    "output_band",
    "section_iri",
]
