"""Calibrate a car with its phone on a road of known profile or IRI, and survey with it.

:mod:`roadest.calibration.fit` fits a half-car to drives over a reference profile
(:func:`calibrate`) and inverts the fitted model (:func:`estimate_profile`);
:mod:`roadest.calibration.quarter` fits a quarter-car to drives over a known road
(:func:`fit_quarter`); :mod:`roadest.calibration.iri_gain` fits a gain on the IRI to a
reference IRI per section (:func:`calibrate_iri_gain`, :class:`IriGain`);
:mod:`roadest.calibration.iri_fit` fits a speed-dependent gain and/or the half-car's
parameters to a reference IRI per section at two or more speeds (:func:`calibrate_iri`).
"""

from .fit import (
    BAND_HZ,
    COHERENCE_MIN,
    FIT_FIELDS,
    MIN_SPEED,
    Calibration,
    Drive,
    Judgement,
    align,
    bounds,
    calibrate,
    calibrate_judged,
    drive,
    estimate_profile,
    output_band,
)
from .iri_fit import IriCalibration, Parameter, calibrate_iri, section_iris
from .iri_gain import IriGain, calibrate_iri_gain, section_iri
from .quarter import fit_quarter

__all__ = [
    "BAND_HZ",
    "COHERENCE_MIN",
    "FIT_FIELDS",
    "MIN_SPEED",
    "Calibration",
    "Drive",
    "Judgement",
    "IriCalibration",
    "IriGain",
    "Parameter",
    "align",
    "bounds",
    "calibrate",
    "calibrate_judged",
    "calibrate_iri",
    "calibrate_iri_gain",
    "drive",
    "estimate_profile",
    "fit_quarter",
    "output_band",
    "section_iri",
    "section_iris",
]
