"""Calibrate on a reference IRI per section: a gain on the IRI of uncalibrated estimates.

A reference IRI per section (start, end, m/km) is one number per section: it cannot identify
a car's ten parameters, only one scalar that the data tell apart from the road, i.e. a gain
on the IRI an uncalibrated estimate gives (IRI is proportional to the profile's amplitude),
fitted through the origin by least squares (:func:`calibrate_iri_gain`); how much it buys,
and that it does not carry across speeds as a physical model does, is measured in
tests/test_calibration.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _checks, iri


@dataclasses.dataclass(frozen=True)
class IriGain:
    """A gain on the IRI of the uncalibrated estimate, fitted on a reference IRI per section
    (:func:`calibrate_iri_gain`).

    Attributes
    ----------
    gain : float
        Multiplies the estimated profile (so the IRI; Gd(n0) by its square).
    speeds_m_s : tuple of float
        Lowest and highest mean speed of the stretches it was fitted on, m/s.
    estimator : str
        The estimator whose IRI it corrects.
    car : str
        The car file it was fitted with ("" for the paper's car).
    sections : int
        Reference sections it was fitted on.
    """

    gain: float
    speeds_m_s: tuple
    estimator: str
    car: str = ""
    sections: int = 0

    def to_dict(self) -> dict:
        """YAML-ready; ``kind: iri_gain`` tells it from a half-car calibration."""
        return {
            "kind": "iri_gain",
            "iri_gain": float(self.gain),
            "speed_range_m_s": [float(v) for v in self.speeds_m_s],
            "estimator": self.estimator,
            "car": self.car,
            "sections": int(self.sections),
        }

    def to_yaml(self, path: str) -> None:
        """Write to ``path`` atomically (:func:`roadest.artifact_files.atomic_path`)."""
        import yaml

        from ..artifact_files import atomic_path

        with atomic_path(path) as tmp, open(tmp, "w") as fh:
            yaml.safe_dump(self.to_dict(), fh, sort_keys=False)

    @classmethod
    def from_dict(cls, data: dict) -> IriGain:
        """Inverse of :meth:`to_dict` (``ValueError`` naming a missing key)."""
        missing = [k for k in ("iri_gain", "speed_range_m_s", "estimator") if k not in data]
        if missing:
            raise ValueError(f"an IRI gain file needs the keys {', '.join(missing)}")
        g = data["iri_gain"]
        if isinstance(g, bool) or not isinstance(g, (int, float)) or not 0 < g < math.inf:
            raise ValueError(f"iri_gain must be a number > 0, got {g!r}")
        lo, hi = (float(v) for v in data["speed_range_m_s"])
        return cls(float(g), (lo, hi), str(data["estimator"]), str(data.get("car") or ""),
                   int(data.get("sections", 0)))  # fmt: skip


def calibrate_iri_gain(estimated, reference) -> float:
    """Gain on the IRI of uncalibrated estimates from a reference IRI per section.

    ``g = sum(ref est) / sum(est^2)``: least squares through the origin (IRI scales with the
    profile's amplitude, so a gain is the one parameter a list of section IRIs identifies;
    see the module docstring).

    Parameters
    ----------
    estimated, reference : array_like
        IRI of the same sections (m/km), the estimate's and the reference's, shape ``(k,)``.

    Returns
    -------
    float
        The gain (multiply estimated IRIs, or the estimated profile, by it).
    """
    est = _checks.finite_signal("estimated", estimated, ndim=(1,), min_length=1)
    ref = _checks.finite_signal("reference", reference, ndim=(1,), min_length=1)
    if est.shape != ref.shape:
        raise ValueError(
            f"estimated and reference must have one IRI per section, got {est.shape} and {ref.shape}"
        )
    if np.any(est < 0) or np.any(ref < 0) or not np.any(est > 0):
        raise ValueError("IRI values must be >= 0 m/km, and some estimated IRI > 0")
    return float(np.dot(ref, est) / np.dot(est, est))


def section_iri(x: np.ndarray, road: np.ndarray, sections) -> np.ndarray:
    """IRI (m/km) of a profile on ``x = j dx`` over sections ``(start_m, end_m)``: the golden
    car run over the whole profile once (:func:`roadest.iri.rectified_slope`), its rectified
    slope averaged within each section."""
    dx = float(x[1] - x[0])
    rs = iri.rectified_slope(road, dx)
    xs = x[: rs.size]
    out = []
    for start, end in sections:
        sel = (xs >= start) & (xs < end)
        if not np.any(sel):
            raise ValueError(
                f"section [{start}, {end}) m lies outside the profile [0, {xs[-1]:.1f}] m"
            )
        out.append(1000.0 * rs[sel].mean())
    return np.array(out)
