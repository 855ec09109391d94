"""Reports on a drive or a measured profile: what ``roadest estimate`` and ``roadest iri``
report, as library results.

:func:`drive_report` estimates the road from a conditioned recording
(:func:`roadest.recording.condition`) stretch by stretch (:func:`roadest.recording.estimate_drive`)
and returns a :class:`DriveReport`: the drive's Gd(n0), ISO 8608 class and IRI, every stretch
between stops with what the estimator identified, the stops, the segment records (with mean
speeds and, when positions were recorded, their ends and paths) and the estimated profile on
the distance grid. :func:`profile_report` does the same for a measured profile
(:class:`ProfileReport`). Both give their JSON (:meth:`DriveReport.as_dict`,
:meth:`DriveReport.to_json`) and the tables the command writes; printing and writing files
is the command's (:mod:`roadest.cli`).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping

import numpy as np

from . import estimators, profiles, recording
from .recording import DX_M, SEGMENT_M, Piece, Recording, Stretch, StretchEstimate

IDENTIFIED = {"m1": "kg", "k1": "N/m", "c1": "N s/m", "waviness": ""}
"""Identified quantities an estimator's info may hold (and their units), reported when present."""
SEGMENT_TABLE_UNITS = "m, m/km, m^3, m/s"
"""Units of the segment table's columns, stored in a Parquet segment report's metadata."""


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
    if est.oracle:
        blind = ", ".join(n for n in estimators.NAMES if not estimators.is_oracle(n))
        raise ValueError(
            f"estimator {est.name!r} is an oracle (it needs the true road); choose a blind one: {blind}"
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
    """What a user should know about a recording: resampling, and a rate too low for the IRI."""
    g = rec.grid
    notes = []
    if g.resampled:
        notes.append(
            f"resampled to a uniform {g.dt * 1e3:.4g} ms grid ({g.irregular} step(s) more than "
            f"{recording.JITTER:.0%} off the median)"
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
        What the file reader said (:meth:`roadest.loggers.ReadReport.as_dict`).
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
        }

    def to_json(self) -> str:
        """The report as one strict-JSON object (NaN and inf as null)."""
        return json.dumps(json_ready(self.as_dict()))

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
        What the file reader said (:meth:`roadest.loggers.ReadReport.as_dict`), kept in the
        report's ``recording``.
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
    est = blind_estimator(estimator)
    check_sensors(est, rec, label)
    try:
        done, skipped, stops = recording.estimate_drive(rec, est.name, car, **options)
    except ValueError as exc:
        raise ValueError(f"estimator {est.name!r} cannot use this recording: {exc}") from None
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
        )
        for e in done
    ]
    records = recording.segment_records(pieces, DX_M, segment_m)
    lines = recording.add_drive(records, rec)
    return DriveReport(
        estimator=est.name,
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
    )


@dataclasses.dataclass(frozen=True)
class ProfileReport:
    """A measured profile reported as ``roadest iri`` does.

    Attributes
    ----------
    source : str
        Where the profile came from (its path).
    meta : dict
        What :func:`roadest.profiles.read_profile` says of it: ``format``, ``channel``,
        ``channels``, ``distance_unit``, ``elevation_unit``.
    points : int
        Points read.
    extent_m : float
        Distance from the first to the last point read, m.
    x, y : ndarray
        The profile on its uniform grid: distance and elevation, m.
    dx : float
        Grid spacing, m (:func:`roadest.profiles.spacing`).
    summary : dict
        ``gd_n0`` (m^3 or None), ``iso_class``, ``iri_m_per_km``, ``length_m`` (m).
    segments : tuple of dict
        The segment records (:func:`roadest.recording.segment_records`).
    segment_length : float
        Segment length in ``segment_unit``.
    segment_unit : str
        ``"m"`` or ``"mi"``.
    iri_method : str
        How the IRI was computed (:func:`roadest.profiles.segment_iri`): ``"uniform"`` on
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
        The profile as read, m (:func:`roadest.profiles.read_profile`).
    segment, segment_unit
        As :func:`drive_report`.
    source : str
        Where it came from.
    meta : mapping, optional
        :func:`roadest.profiles.read_profile`'s description (default: a table in m).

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
    dx = profiles.spacing(distance)
    x, y = profiles.resample(distance, elevation, dx)
    piece = Piece(float(x[0]), y)
    summary = recording.summarise([piece], dx)
    records = recording.segment_records([piece], dx, segment_m)
    method = "uniform"
    if not profiles.is_uniform(distance):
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
    (:func:`roadest.profiles.segment_iri`) into its segment records and summary, in place.

    The records (laid from the first point, as the exact method's segments) keep their
    Gd(n0) and class from the resampled grid; each record's ``iri_m_per_km`` becomes the
    exact one of the segment starting where it starts, and the summary's the length-weighted
    mean of them. Returns the method's name.
    """
    edges, values, method = profiles.segment_iri(distance, elevation, segment_m)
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
    "IDENTIFIED",
    "DriveReport",
    "NothingEstimated",
    "ProfileReport",
    "blind_estimator",
    "check_sensors",
    "drive_report",
    "identified",
    "json_ready",
    "profile_report",
    "recording_notes",
    "stretch_record",
    "stretch_records",
]
