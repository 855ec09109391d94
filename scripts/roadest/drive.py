"""Reports on a drive or a measured profile: what ``roadest estimate`` and ``roadest iri``
report, as library results.

docs/modules.md (roadest.drive) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping

import numpy as np

from . import calibration as calib
from . import conditioning, estimators, profile_files, recording
from . import sections as sections_mod
from .recording import DX_M, SEGMENT_M, Piece, Recording, Stretch, StretchEstimate

IDENTIFIED = {
    "m1": "kg",
    "k1": "N/m",
    "c1": "N s/m",
    "body_frequency_hz": "Hz",
    "damping_ratio": "",
    "waviness": "",
    "m1_sd_pct": "%",
    "body_frequency_hz_sd_pct": "%",
    "damping_ratio_sd_pct": "%",
}
"""Identified quantities an estimator's info may hold (and their units), reported when present;
``<name>_sd_pct`` is the relative standard deviation of ``<name>`` (``adaptive``)."""
DEFAULT_ESTIMATORS = {"a1": "wiener", "wheel": "adaptive"}
"""The default estimator for each sensor set: a phone's ``a1`` alone, and ``a1`` with the
wheel's sensors (``a2``, ``deflection``); the one the realism study (Table 9, quarter-car and
half-car conditions) shows least wrong for that set (docs/estimators.md)."""
DEFAULT_ESTIMATOR_TEXT = "wiener for a1 alone (a phone), adaptive with a2 or deflection"
"""How the command's help names the defaults."""
SPECTRAL = ("wiener", "kalman")
"""Estimators that read the sensor's noise floor from the top of the recorded band."""
FROM_ABOVE_BAND = ("adaptive",)
"""Estimators that identify the car from the recording above the road's band (the wheel's
resonance, and the sensor's noise floor at the top of the recorded band): a1 is confined
below the band only, the estimated road in distance on both sides. Confined above too, the
noise floor is filtered away and the identification ends on a physical bound (measured with
experiments/how_far.py: the car 40 % off, a1 alone at 1 kHz, 18.5 % IRI error with every road
falling back to the nominal car, against 2.5 % confined below only)."""
A1_CAR_NOTE = (
    "from a1 alone the recording does not determine the car: at one speed every car within "
    "the physical ranges has a road on which it records the same a1, so the car identified "
    "here comes from the estimator's road prior (docs/adaptive.md, 'at one speed the bent road "
    "has twins'); state what you know of the car (its uncertainties in the car file) or "
    "calibrate it on a reference road"
)
"""Said where an estimator identifies the car (:data:`FROM_ABOVE_BAND`) from ``a1`` alone."""
UNCALIBRATED_NOTE = (
    "the IRI comes from an UNCALIBRATED car (the nominal quarter-car: the paper's, or --car); "
    "on a simulated half-car with a phone in the cabin such an IRI is far off and moves with "
    "speed, and calibrated on a reference road it comes close (the realism study's Table 9, "
    "docs/results.md): calibrate the car once on a known road (roadest calibrate) and "
    "estimate with --calibration"
)
"""What an estimate without a calibration is worth: printed and put in the JSON (the figures
are Table 9's half-car rows, in docs/results.md; the note quotes none)."""
IRI_GAIN_NOTE = (
    "a gain on the IRI does not carry over to other speeds (measured: fitted at 15 m/s, 2.5 % "
    "off there but 16 % at 10 m/s and 38 % at 20 m/s): survey at the speeds it was fitted at, "
    "or calibrate on a reference profile (--reference) instead"
)
"""What a gain fitted on a reference IRI is worth (tests/test_calibration.py)."""
SEGMENT_TABLE_UNITS = "m, m/km, m^3, m/s"
"""Units of the segment table's columns, stored in a Parquet segment report's metadata."""


def default_estimator(sensors) -> str:
    """The default estimator for a recording's sensors (:data:`DEFAULT_ESTIMATORS`)."""
    return DEFAULT_ESTIMATORS["wheel" if set(sensors) - {"a1"} else "a1"]


def car_notes(estimator: str, sensors) -> list[str]:
    """What to say of the car an estimator identifies from these sensors: :data:`A1_CAR_NOTE`
    for an identifying estimator (:data:`FROM_ABOVE_BAND`) on ``a1`` alone, else nothing."""
    return [A1_CAR_NOTE] if estimator in FROM_ABOVE_BAND and set(sensors) == {"a1"} else []


def confined_options(estimator: str, sensors) -> dict:
    """Options of :func:`roadest.recording.estimate_drive` (the estimator's among them) for a
    recording confined to the road's band.

    With ``a1`` alone the recording is confined above as well as below
    (:func:`roadest.recording.signal_band`): what lies above the band is then not the sensor's
    noise, and a spectral estimator (:data:`SPECTRAL`) reads no noise floor from it
    (``noise_band_hz="none"``), so that its inversion does not depend on the logger's rate;
    ``wiener`` inverts the car's continuous response (``warp=False``: a real car is not the
    Newmark recursion the warp is exact for, and warped at 50 Hz its 20 Hz is read at 50 Hz).
    An estimator that identifies the car from above the band (:data:`FROM_ABOVE_BAND`) gets
    ``a1`` confined below only (``signal_top=False``).
    """
    if set(sensors) - {"a1"}:
        return {}
    if estimator in SPECTRAL:
        return {"noise_band_hz": "none", **({"warp": False} if estimator == "wiener" else {})}
    if estimator in FROM_ABOVE_BAND:
        return {"signal_top": False}
    return {}


class NothingEstimated(ValueError):
    """No stretch of a recording could be estimated.

    Attributes
    ----------
    skipped : tuple of Stretch
        Every stretch, each with the reason it was left out.
    stops : tuple of dict
        The stops (:func:`roadest.recording.find_stretches`).
    """

    def __init__(self, message: str, skipped: tuple[Stretch, ...], stops: tuple[dict, ...]):
        super().__init__(message)
        self.skipped = skipped
        self.stops = stops


def json_ready(value):
    """A copy of ``value`` ready for strict JSON: NaN and inf to None, numpy scalars to
    Python numbers, tuples to lists."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def blind_estimator(name: str) -> estimators.Estimator:
    """The registered estimator ``name``, which must be blind (not an oracle).

    Raises
    ------
    ValueError
        An unknown name, or an oracle (a user's recording has no true road), naming the blind
        estimators.
    """
    est = estimators.get(name)
    blind = ", ".join(estimators.recording_names())
    if est.oracle:
        raise ValueError(
            f"estimator {est.name!r} is an oracle (it needs the true road); choose a blind one: {blind}"
        )
    if est.reference:
        raise ValueError(
            f"estimator {est.name!r} is the study's calibrated car; for a recording, calibrate "
            f"yours with 'roadest calibrate' and estimate with --calibration, or choose: {blind}"
        )
    return est


def check_sensors(est: estimators.Estimator, rec: Recording, label: str) -> None:
    """``ValueError`` naming the sensors ``est`` needs that the recording ``label`` lacks."""
    missing = [s for s in est.sensors if s not in rec.sensors]
    if missing:
        raise ValueError(
            f"estimator {est.name!r} needs sensor column(s) {', '.join(est.sensors)}; {label} lacks {', '.join(missing)} "
            f"(it has {', '.join(rec.sensors)})"
        )


def recording_notes(rec: Recording) -> list[str]:
    """What a user should know about a recording: resampling, position jumps bridged, and a
    rate too low for the IRI."""
    g = rec.grid
    notes = []
    if g.resampled:
        notes.append(
            f"resampled to a uniform {g.dt * 1e3:.4g} ms grid ({g.irregular} step(s) more than "
            f"{recording.JITTER:.0%} off the median)"
        )
    for t0, dt, apart, bridged in rec.fixes.jumps if rec.fixes is not None else ():
        notes.append(
            f"the positions jump {apart:.0f} m in {dt:.1f} s at t = {t0:.1f} s, faster than"
            f" {conditioning.MAX_SPEED_M_S:g} m/s: the path there is bridged at the speed around"
            f" it ({bridged:.0f} m); segments across it carry the jump's distance error"
        )
    v_top = float(np.max(rec.speed))
    if v_top > 0 and g.rate_hz / 2 / v_top < 1.0:
        notes.append(
            f"at {g.rate_hz:.4g} Hz and up to {v_top:.3g} m/s the recording resolves wavelengths "
            f"down to {2 * v_top / g.rate_hz:.2g} m only (the IRI needs about 1 m)"
        )
    return notes


def identified(info: Mapping) -> dict[str, float]:
    """The :data:`IDENTIFIED` quantities an estimator's ``info`` holds, as floats."""
    return {k: float(info[k]) for k in IDENTIFIED if k in info and info[k] is not None}


def info_text(info: Mapping, key: str) -> str:
    """A string-valued info entry (``bound``, ``fallback``): a str, or an array of str (its
    first element); "" when absent."""
    v = info.get(key)
    if v is None:
        return ""
    if isinstance(v, str):
        return v
    v = np.asarray(v, dtype=object).ravel()
    return str(v[0]) if v.size else ""


HELD_UNITS = {"m1": "kg", "body_frequency": "Hz", "damping_ratio": ""}
"""Units of the coordinates the adaptive search holds at the nominal car's value."""


def nominal_held(car) -> dict[str, float]:
    """The nominal car's value of each coordinate the adaptive search may hold: ``m1`` (kg),
    ``body_frequency`` (Hz, ``sqrt(k1 / m1) / 2 pi``), ``damping_ratio`` (``c1 / 2 sqrt(k1 m1)``)."""
    m1, k1, c1 = float(car.m1), float(car.k1), float(car.c1)
    return {
        "m1": m1,
        "body_frequency": math.sqrt(k1 / m1) / (2 * math.pi),
        "damping_ratio": c1 / (2 * math.sqrt(k1 * m1)),
    }


def bound_record(info: Mapping) -> dict:
    """``at_bound`` (bool), ``bound`` and ``fallback`` (str) of an estimator's info
    (``adaptive``'s; empty for estimators that search no bounds)."""
    if "at_bound" not in info:
        return {}
    return {
        "at_bound": bool(np.asarray(info["at_bound"]).ravel()[0]),
        "bound": info_text(info, "bound"),
        "fallback": info_text(info, "fallback"),
        **({"held_at": info_text(info, "held_at")} if "held_at" in info else {}),
    }


def bound_text(info: Mapping, car) -> str | None:
    """What a search that ended on a physical bound did, for people, e.g. "search for m1
    ended on its lower bound: m1 held at the nominal 372 kg"; None when it did not."""
    rec = bound_record(info)
    if not rec.get("at_bound"):
        return None
    sides = {"low": "lower", "high": "upper"}
    hits = []
    for item in filter(None, (b.strip() for b in rec["bound"].split(","))):
        name, _, side = item.rpartition(" ")
        hits.append(f"{name or side} ended on its {sides.get(side, side)} bound")
    nominal, where = nominal_held(car), "at the nominal"
    if info_text(info, "held_at") == "bound":  # held where the search ended
        keys = {"m1": "m1", "body_frequency": "body_frequency_hz", "damping_ratio": "damping_ratio"}
        nominal = {k: float(np.asarray(info[v]).ravel()[0]) for k, v in keys.items() if v in info}
        where = "on its bound,"
    held = []
    for name in filter(None, (h.strip() for h in rec["fallback"].split(","))):
        v, unit = nominal.get(name), HELD_UNITS.get(name, "")
        held.append(
            name if v is None else f"{name} held {where} {v:.4g}{' ' + unit if unit else ''}"
        )
    text = "search for " + ", ".join(hits) if hits else "search ended on a bound"
    return text + (": " + ", ".join(held) if held else "")


def is_flagged(e: StretchEstimate) -> bool:
    """Whether the estimator flagged a stretch (not converged or implausible)."""
    return bool(e.info.get("flag", False))


def stretch_record(st: Stretch) -> dict:
    """Where and when a stretch between stops lies (m, s) and its mean speed (m/s)."""
    return {
        "start_m": st.start_m,
        "end_m": st.end_m,
        "start_s": st.start_s,
        "end_s": st.end_s,
        "mean_speed_m_s": st.mean_speed,
    }


def stretch_records(
    estimates: tuple[StretchEstimate, ...], skipped: tuple[Stretch, ...], dx: float = DX_M
) -> list[dict]:
    """The stretch records of a drive, in time order: estimated ones with their band speed,
    the distances reported (m) and what was identified; skipped ones with their reason."""
    records = [
        {
            **stretch_record(e.stretch),
            "band_speed_m_s": e.band_speed,
            "estimated": True,
            "reported_from_m": (e.k0 + e.report.start) * dx,
            "reported_to_m": (e.k0 + e.report.stop - 1) * dx,
            "identified": identified(e.info),
            **bound_record(e.info),
            "flag": is_flagged(e),
            "reason": None,
        }
        for e in estimates
    ]
    records += [{**stretch_record(st), "estimated": False, "reason": st.reason} for st in skipped]
    return sorted(records, key=lambda d: d["start_s"])


def _segment_columns(records) -> dict[str, list]:
    keys = list(records[0]) if records else ["start_m", "end_m"]
    return {k: [r.get(k) for r in records] for k in keys}


@dataclasses.dataclass(frozen=True)
class DriveReport:
    """The road estimated from one recording, reported as ``roadest estimate`` does.

    Attributes
    ----------
    estimator : str
        The blind estimator that ran.
    recording : Recording
        The conditioned recording.
    notes : tuple of str
        What to know about the recording (:func:`recording_notes`).
    estimates : tuple of StretchEstimate
        The estimated stretches: the road on the distance grid (margins included), the
        reported slice, the band speed (m/s) and the estimator's diagnostics.
    skipped : tuple of Stretch
        Stretches left out, each with its ``reason``.
    stops : tuple of dict
        ``start_s``, ``end_s`` (s) and ``at_m`` (m) of each stop.
    stretches : tuple of dict
        :func:`stretch_records`: every stretch in time order, with what was identified.
    summary : dict
        The whole drive's ``gd_n0`` (m^3 or None), ``iso_class``, ``iri_m_per_km`` and
        ``length_m`` (reported, m) (:func:`roadest.recording.summarise`).
    segments : tuple of dict
        The segment records (:func:`roadest.recording.segment_records` and
        :func:`roadest.recording.add_drive`).
    lines : tuple of list
        Each segment's path ``[[lon, lat], ...]`` (degrees); empty without positions.
    segment_length : float
        Segment length in ``segment_unit``.
    segment_unit : str
        ``"m"`` or ``"mi"``.
    dx : float
        Spacing of the distance grid, m.
    read : dict or None
        What the file reader said (:meth:`roadest.logger_files.ReadReport.as_dict`).
    sections : tuple of dict or None
        With a road network: one record per section driven (:func:`drive_sections`); None
        without one.
    section_lines : tuple of list
        Each driven section's ``[[lon, lat], ...]`` (its geometry in the network file).
    calibration : dict or None
        The calibration the road was estimated with (:func:`calibration_record`); None: an
        uncalibrated car (:data:`UNCALIBRATED_NOTE`).
    """

    estimator: str
    recording: Recording
    notes: tuple[str, ...]
    estimates: tuple[StretchEstimate, ...]
    skipped: tuple[Stretch, ...]
    stops: tuple[dict, ...]
    stretches: tuple[dict, ...]
    summary: dict
    segments: tuple[dict, ...]
    lines: tuple[list, ...]
    segment_length: float
    segment_unit: str
    dx: float = DX_M
    read: dict | None = None
    sections: tuple[dict, ...] | None = None
    section_lines: tuple[list, ...] = ()
    calibration: dict | None = None

    @property
    def segment_m(self) -> float:
        """Segment length, m."""
        return recording.segment_length(self.segment_length, self.segment_unit)

    @property
    def has_positions(self) -> bool:
        """Whether the recording had positions (so the segments have ends and paths)."""
        return self.recording.fixes is not None

    def recording_dict(self) -> dict:
        """What was read: rows, rate (Hz), duration (s), length (m), speed source, offsets
        removed (sensor units), resampling, positions and notes."""
        rec, g = self.recording, self.recording.grid
        return {
            "rows": rec.rows,
            "rate_hz": g.rate_hz,
            "duration_s": (g.n - 1) * g.dt,
            "length_m": float(rec.distance[-1]),
            "speed_source": rec.speed_source,
            "offsets": dict(rec.offsets),
            "resampled": g.resampled,
            "irregular_steps": g.irregular,
            "positions": self.has_positions,
            "notes": list(self.notes),
            "read": self.read,
        }

    def as_dict(self) -> dict:
        """The whole report as ``roadest estimate --json`` prints it (before :func:`json_ready`)."""
        return {
            "estimator": self.estimator,
            "gd_n0": self.summary["gd_n0"],
            "iso_class": self.summary["iso_class"],
            "iri_m_per_km": self.summary["iri_m_per_km"],
            "reported_m": self.summary["length_m"],
            "segment_m": self.segment_m,
            "segment": {"length": self.segment_length, "unit": self.segment_unit},
            "recording": self.recording_dict(),
            "stretches": [dict(s) for s in self.stretches],
            "stops": [dict(s) for s in self.stops],
            "segments": [dict(r) for r in self.segments],
            "sections": None if self.sections is None else [dict(r) for r in self.sections],
            "car_notes": car_notes(self.estimator, self.recording.sensors),
            "calibrated": self.calibration is not None,
            "calibration": self.calibration,
            "calibration_note": UNCALIBRATED_NOTE if self.calibration is None else None,
        }

    def to_json(self) -> str:
        """The report as one strict-JSON object (NaN and inf as null)."""
        return json.dumps(json_ready(self.as_dict()))

    def section_columns(self) -> dict[str, list]:
        """The section records as table columns (one row per section driven)."""
        return _segment_columns(list(self.sections or ()))

    def sections_geojson(self) -> dict:
        """The sections driven as a GeoJSON FeatureCollection (their network geometry, the
        record as properties)."""
        return json_ready(recording.geojson(list(self.sections or ()), list(self.section_lines)))

    def profile_columns(self) -> dict[str, np.ndarray]:
        """The estimated profile: ``distance_m`` (m), ``elevation_m`` (m, mean removed per
        stretch) and ``reported`` (outside the margins), margins included."""
        done = self.estimates
        return {
            "distance_m": np.concatenate(
                [(e.k0 + np.arange(e.elevation.size)) * self.dx for e in done]
            ),
            "elevation_m": np.concatenate([e.elevation for e in done]),
            "reported": np.concatenate(
                [
                    (np.arange(e.elevation.size) >= e.report.start)
                    & (np.arange(e.elevation.size) < e.report.stop)
                    for e in done
                ]
            ),
        }

    def profile_metadata(self) -> dict[str, str]:
        """Key-value metadata of a Parquet profile file: grid spacing, estimator, units."""
        return {"dx_m": repr(self.dx), "estimator": self.estimator, "units": "m"}

    def segment_columns(self) -> dict[str, list]:
        """The segment records as table columns (one row per segment)."""
        return _segment_columns(self.segments)

    def geojson(self) -> dict:
        """The segments as a GeoJSON FeatureCollection; ``ValueError`` without positions."""
        if not self.has_positions:
            raise ValueError(
                "GeoJSON needs positions, and the recording has none (record lat, lon)"
            )
        return json_ready(recording.geojson(list(self.segments), list(self.lines)))


def drive_report(
    rec: Recording,
    estimator: str,
    car,
    segment: float = SEGMENT_M,
    segment_unit: str = "m",
    *,
    label: str = "the recording",
    read: dict | None = None,
    sections: list | None = None,
    calibration=None,
    calibration_file: str | None = None,
    **options,
) -> DriveReport:
    """Estimate the road over a recording and report it per segment.

    Parameters
    ----------
    rec : Recording
        From :func:`roadest.recording.condition`.
    estimator : str
        A blind estimator (:func:`blind_estimator`).
    car : roadest.vehicle.QuarterCar
        The nominal vehicle.
    segment : float
        Segment length in ``segment_unit`` (> 0).
    segment_unit : str
        ``"m"`` or ``"mi"`` (:func:`roadest.recording.segment_length`).
    label : str
        How error messages name the recording (e.g. its path).
    read : dict, optional
        What the file reader said (:meth:`roadest.logger_files.ReadReport.as_dict`), kept in the
        report's ``recording``.
    sections : list of roadest.sections.Section, optional
        A road network (:func:`roadest.sections.read_sections`): the drive is matched to it
        by its positions and reported per section driven (:func:`drive_sections`).
    calibration : roadest.calibration.Calibration or roadest.calibration.IriGain, optional
        A calibrated half-car (the road is then its inversion,
        :func:`calibrated_drive`, and ``estimator`` and ``car`` are not used), or a gain on
        the IRI of the uncalibrated estimate (:class:`roadest.calibration.IriGain`: the estimated profile is
        scaled by it).
    calibration_file : str, optional
        Where the calibration came from (kept in the report).
    **options
        Passed to the estimator.

    Returns
    -------
    DriveReport

    Raises
    ------
    ValueError
        An unknown or oracle estimator, a sensor it needs missing, a bad segment length, or
        a recording the estimator cannot use; :class:`NothingEstimated` when no stretch
        could be estimated.
    """
    segment_m = recording.segment_length(segment, segment_unit)
    if calibration is not None and not isinstance(calibration, calib.IriGain):
        name = CALIBRATED
        done, skipped, stops = calibrated_drive(rec, calibration)
    else:
        est = blind_estimator(estimator)
        name = est.name
        check_sensors(est, rec, label)
        try:
            done, skipped, stops = recording.estimate_drive(rec, est.name, car, **options)
        except ValueError as exc:
            raise ValueError(f"estimator {est.name!r} cannot use this recording: {exc}") from None
        if calibration is not None:
            done = [dataclasses.replace(e, elevation=e.elevation * calibration.gain) for e in done]
    if not done:
        reasons = "; ".join(st.reason for st in skipped) or "the vehicle never moved"
        raise NothingEstimated(
            f"no stretch of {label} could be estimated: {reasons}", tuple(skipped), tuple(stops)
        )
    pieces = [
        Piece(
            (e.k0 + e.report.start) * DX_M,
            e.elevation[e.report],
            "the estimator flagged this stretch" if is_flagged(e) else None,
            e.confined,
        )
        for e in done
    ]
    records = recording.segment_records(pieces, DX_M, segment_m)
    lines = recording.add_drive(records, rec)
    by_section, section_lines = None, ()
    if sections is not None:
        by_section, section_lines = drive_sections(rec, done, sections, label=label)
    return DriveReport(
        estimator=name,
        recording=rec,
        notes=tuple(recording_notes(rec)),
        estimates=tuple(done),
        skipped=tuple(skipped),
        stops=tuple(stops),
        stretches=tuple(stretch_records(done, skipped)),
        summary=recording.summarise(pieces, DX_M),
        segments=tuple(records),
        lines=tuple(lines),
        segment_length=segment,
        segment_unit=segment_unit,
        read=read,
        sections=None if by_section is None else tuple(by_section),
        section_lines=tuple(section_lines),
        calibration=None
        if calibration is None
        else calibration_record(calibration, calibration_file),
    )


CALIBRATED = "calibrated half-car"
"""The report's ``estimator`` when the road is a calibrated half-car's inversion."""


def calibration_record(calibration, path: str | None = None) -> dict:
    """What a report says of the calibration it used: ``file``, ``kind`` (``"half-car"`` or
    ``"iri_gain"``) and, for a half-car, its fitted ``parameters`` (SI units), ``gain``,
    ``r2`` per drive, ``speeds_m_s``, ``trusted_hz`` and ``trusted_cycles_m`` per drive and
    ``on_bound``, its ``source`` (``"profile"`` or ``"section_iri"``) and speed-dependent
    gain (``iri_speed_exponent``, ``iri_speed_ref_m_s``); for a gain, ``iri_gain`` and
    ``speed_range_m_s``."""
    if isinstance(calibration, calib.IriGain):
        return {"file": path, **calibration.to_dict(), "note": IRI_GAIN_NOTE}
    return {
        "file": path,
        "kind": "half-car",
        "parameters": calibration.car.as_dict(),
        "gain": calibration.gain,
        "iri_gain": calibration.iri_gain,
        "source": calibration.source,
        "iri_speed_exponent": calibration.iri_speed_exponent,
        "iri_speed_ref_m_s": calibration.iri_speed_ref_m_s,
        "r2": list(calibration.r2),
        "speeds_m_s": list(calibration.speeds),
        "trusted_hz": [list(b) for b in calibration.trusted_hz],
        "trusted_cycles_m": [list(b) for b in calibration.trusted_cycles_m],
        "on_bound": list(calibration.on_bound),
    }


def calibrated_drive(
    rec: Recording,
    calibration,
    *,
    dx: float = DX_M,
    margin_m: float = recording.MARGIN_M,
    min_speed: float = recording.MIN_SPEED,
) -> tuple[list[StretchEstimate], list[Stretch], list[dict]]:
    """As :func:`roadest.recording.estimate_drive`, with a calibrated half-car's inversion
    (:func:`roadest.calibration.estimate_profile` on ``a1`` and the distance travelled) over
    every stretch between stops; a stretch it refuses is left out with its reason."""

    if "a1" not in rec.sensors:
        raise ValueError(f"a calibrated car needs a1; the recording has {', '.join(rec.sensors)}")

    def one(st, part):
        d = rec.distance[part]
        x, road = calib.estimate_profile(calibration, rec.sensors["a1"][part], rec.dt, distance=d, dx=dx)  # fmt: skip
        k0, k1 = recording.grid_range(float(d[0]), float(d[-1]), dx)
        band = calib.output_band(calibration, np.gradient(d, rec.dt))
        return k0, np.interp(np.arange(k0, k1) * dx - d[0], x, road), st.mean_speed, {"calibrated": True}, band  # fmt: skip

    return recording.drive_stretches(
        rec, one, "the calibrated car refused it", dx=dx, margin_m=margin_m, min_speed=min_speed
    )


def _narrowest(bands):
    """The band within every one of ``bands`` (cycles/m), or None if none is a band."""
    given = [b for b in bands if b is not None]
    if not given:
        return None
    return max(b[0] for b in given), min(b[1] for b in given)


SECTION_STEP_M = 0.5
"""Spacing of the drive points matched to a network, m of drive distance."""
SECTION_TOLERANCE_M = 15.0
"""Largest distance of a drive point from its section, m (:func:`roadest.sections.match_drive`)."""


def _clip(iv: sections_mod.Interval, lo: float, hi: float) -> sections_mod.Interval | None:
    """The part of a matched run within drive distance ``[lo, hi]`` (its chainage
    interpolated linearly), or None."""
    a, b = max(iv.start_m, lo), min(iv.end_m, hi)
    if b <= a:
        return None
    span = max(iv.end_m - iv.start_m, 1e-12)
    rate = (iv.chainage_end_m - iv.chainage_start_m) / span
    return sections_mod.Interval(
        a,
        b,
        iv.chainage_start_m + rate * (a - iv.start_m),
        iv.chainage_start_m + rate * (b - iv.start_m),
        iv.direction,
    )


def drive_sections(
    rec: Recording,
    estimates,
    sections: list,
    *,
    label: str = "the recording",
    dx: float = DX_M,
    tolerance_m: float = SECTION_TOLERANCE_M,
) -> tuple[list[dict], list[list]]:
    """The estimated road per section of a network, for the sections the drive covered.

    The drive's positions every :data:`SECTION_STEP_M` of distance are matched to the
    sections (:func:`roadest.sections.match_drive`), each matched run cut to the reported
    parts of the estimated stretches (the margins and stops are not estimated), and the
    estimated profile reported per section (:func:`roadest.sections.section_records`: IRI,
    Gd(n0), ISO class, ``covered_m`` and a flag for a section covered less than 90 %).

    Parameters
    ----------
    rec : Recording
        With positions (``ValueError`` without).
    estimates : sequence of StretchEstimate
        The estimated stretches (on the grid ``x = k dx``).
    sections : list of roadest.sections.Section
    label : str
        How messages name the recording.
    dx : float
        Grid spacing of the estimates, m.
    tolerance_m : float
        Largest distance from a section, m.

    Returns
    -------
    records : list of dict
        :func:`roadest.sections.section_records` of each section driven (``runs`` > 0).
    lines : list of list
        Their geometries ``[[lon, lat], ...]``.
    """
    if rec.fixes is None:
        raise ValueError(
            f"sections are matched by position, and {label} has no positions (record lat, lon)"
        )
    d = np.append(np.arange(0.0, float(rec.distance[-1]), SECTION_STEP_M), rec.distance[-1])
    lat, lon = rec.fixes.at(recording.time_at_distance(rec.distance, rec.time, d))
    match = sections_mod.match_drive(lat, lon, None, d, sections, tolerance_m)
    reported = [((e.k0 + e.report.start) * dx, (e.k0 + e.report.stop - 1) * dx) for e in estimates]
    intervals = {
        sid: [c for iv in runs for lo, hi in reported if (c := _clip(iv, lo, hi)) is not None]
        for sid, runs in match.intervals.items()
    }
    x = np.concatenate([(e.k0 + np.arange(e.report.start, e.report.stop)) * dx for e in estimates])
    y = np.concatenate([e.elevation[e.report] for e in estimates])
    records = sections_mod.section_records(
        x, y, sections_mod.DriveMatch(intervals, match.section), sections,
        confined=_narrowest([e.confined for e in estimates]),
    )  # fmt: skip
    geometry = {s.id: [[float(o), float(a)] for o, a in zip(s.lon, s.lat)] for s in sections}
    driven = [r for r in records if r["runs"] > 0]
    return driven, [geometry[r["id"]] for r in driven]


@dataclasses.dataclass(frozen=True)
class ProfileReport:
    """A measured profile reported as ``roadest iri`` does.

    Attributes
    ----------
    source : str
        Where the profile came from (its path).
    meta : dict
        What :func:`roadest.profile_files.read_profile` says of it: ``format``, ``channel``,
        ``channels``, ``distance_unit``, ``elevation_unit``.
    points : int
        Points read.
    extent_m : float
        Distance from the first to the last point read, m.
    x, y : ndarray
        The profile on its uniform grid: distance and elevation, m.
    dx : float
        Grid spacing, m (:func:`roadest.profile_files.spacing`).
    summary : dict
        ``gd_n0`` (m^3 or None), ``iso_class``, ``iri_m_per_km``, ``length_m`` (m).
    segments : tuple of dict
        The segment records (:func:`roadest.recording.segment_records`).
    segment_length : float
        Segment length in ``segment_unit``.
    segment_unit : str
        ``"m"`` or ``"mi"``.
    iri_method : str
        How the IRI was computed (:func:`roadest.profile_files.segment_iri`): ``"uniform"`` on
        the points, resampled, or ``"exact piecewise-linear (irregular spacing)"``.
    """

    source: str
    meta: dict
    points: int
    extent_m: float
    x: np.ndarray
    y: np.ndarray
    dx: float
    summary: dict
    segments: tuple[dict, ...]
    segment_length: float
    segment_unit: str
    iri_method: str = "uniform"

    @property
    def segment_m(self) -> float:
        """Segment length, m."""
        return recording.segment_length(self.segment_length, self.segment_unit)

    def as_dict(self) -> dict:
        """The whole report as ``roadest iri --json`` prints it (before :func:`json_ready`)."""
        return {
            "profile": self.source,
            "format": self.meta["format"],
            "channel": self.meta["channel"],
            "dx_m": self.dx,
            "iri_method": self.iri_method,
            "gd_n0": self.summary["gd_n0"],
            "iso_class": self.summary["iso_class"],
            "iri_m_per_km": self.summary["iri_m_per_km"],
            "length_m": self.summary["length_m"],
            "segment_m": self.segment_m,
            "segment": {"length": self.segment_length, "unit": self.segment_unit},
            "segments": [dict(r) for r in self.segments],
        }

    def to_json(self) -> str:
        """The report as one strict-JSON object (NaN and inf as null)."""
        return json.dumps(json_ready(self.as_dict()))

    def segment_columns(self) -> dict[str, list]:
        """The segment records as table columns (one row per segment)."""
        return _segment_columns(self.segments)


def profile_report(
    distance: np.ndarray,
    elevation: np.ndarray,
    segment: float = SEGMENT_M,
    segment_unit: str = "m",
    *,
    source: str = "the profile",
    meta: Mapping | None = None,
) -> ProfileReport:
    """Report a measured profile per segment: resampled to its uniform grid, Gd(n0), ISO
    8608 class and IRI for the whole and per segment from its first point.

    Parameters
    ----------
    distance, elevation : ndarray
        The profile as read, m (:func:`roadest.profile_files.read_profile`).
    segment, segment_unit
        As :func:`drive_report`.
    source : str
        Where it came from.
    meta : mapping, optional
        :func:`roadest.profile_files.read_profile`'s description (default: a table in m).

    Returns
    -------
    ProfileReport
    """
    segment_m = recording.segment_length(segment, segment_unit)
    meta = dict(
        meta
        or {
            "format": "table",
            "distance_unit": "m",
            "elevation_unit": "m",
            "channel": None,
            "channels": [],
        }
    )
    dx = profile_files.spacing(distance)
    x, y = profile_files.resample(distance, elevation, dx)
    piece = Piece(float(x[0]), y)
    summary = recording.summarise([piece], dx)
    records = recording.segment_records([piece], dx, segment_m)
    method = "uniform"
    if not profile_files.is_uniform(distance):
        method = exact_iri(distance, elevation, segment_m, records, summary)
    return ProfileReport(
        source=str(source),
        meta=meta,
        points=int(np.asarray(distance).size),
        extent_m=float(distance[-1] - distance[0]),
        x=x,
        y=y,
        dx=dx,
        summary=summary,
        segments=tuple(records),
        segment_length=segment,
        segment_unit=segment_unit,
        iri_method=method,
    )


def exact_iri(distance, elevation, segment_m: float, records: list[dict], summary: dict) -> str:
    """Put the exact piecewise-linear IRI of an irregularly spaced profile
    (:func:`roadest.profile_files.segment_iri`) into its segment records and summary, in place.

    The records (laid from the first point, as the exact method's segments) keep their
    Gd(n0) and class from the resampled grid; each record's ``iri_m_per_km`` becomes the
    exact one of the segment starting where it starts, and the summary's the length-weighted
    mean of them. Returns the method's name.
    """
    edges, values, method = profile_files.segment_iri(distance, elevation, segment_m)
    x0 = float(np.asarray(distance, dtype=float)[0])
    starts = x0 + edges[:-1]
    for r in records:
        j = int(np.argmin(np.abs(starts - r["start_m"])))
        if abs(starts[j] - r["start_m"]) < 1e-6 * max(segment_m, 1.0):
            r["iri_m_per_km"] = float(values[j])
    widths = np.diff(edges)
    summary["iri_m_per_km"] = float(np.sum(values * widths) / np.sum(widths))
    return method


__all__ = [
    "CALIBRATED",
    "IDENTIFIED",
    "IRI_GAIN_NOTE",
    "UNCALIBRATED_NOTE",
    "A1_CAR_NOTE",
    "car_notes",
    "calibrated_drive",
    "calibration_record",
    "DriveReport",
    "NothingEstimated",
    "ProfileReport",
    "blind_estimator",
    "check_sensors",
    "drive_report",
    "drive_sections",
    "identified",
    "json_ready",
    "profile_report",
    "recording_notes",
    "stretch_record",
    "stretch_records",
]
