"""The segment report: IRI, Gd(n0) and ISO 8608 class per fixed-length segment, positions and
GeoJSON.

See docs/recordings.md.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _checks, iri, iso8608
from .conditioning import Recording
from .confinement import band_gain
from .units import BAND

SEGMENT_M = 100.0
"""Default reporting segment, m."""
SEGMENT_UNITS = {"m": 1.0, "mi": 1609.344}
"""Units accepted for the segment length, with their length in metres (international mile)."""
SHORT_TOL = 0.01
"""A segment shorter than ``(1 - SHORT_TOL)`` times the segment length is flagged as short."""
MIN_GD_M = 20.0
"""Shortest estimated piece of a segment that enters its Gd(n0) fit, m."""
LineString = list
"""A GeoJSON LineString's coordinates: ``[[lon, lat], ...]``, degrees."""


# ----------------------------------------------------------------------------- segments


def segment_length(value: float, unit: str = "m") -> float:
    """Segment length in metres from a value and its unit (``"m"`` or ``"mi"``).

    Raises
    ------
    ValueError
        An unknown unit (naming the allowed ones) or a value that is not > 0.
    """
    if unit not in SEGMENT_UNITS:
        raise ValueError(f"segment unit must be one of {', '.join(SEGMENT_UNITS)}, got {unit!r}")
    return _checks.positive("segment length", value) * SEGMENT_UNITS[unit]


@dataclasses.dataclass(frozen=True)
class Piece:
    """A stretch of road on the distance grid ``x = start_m + i dx``.

    Attributes
    ----------
    start_m : float
        Distance of ``elevation[0]``, m.
    elevation : ndarray
        Elevation, m.
    flagged : str or None
        A reason carried into every segment that uses this piece (e.g. the estimator
        flagged it).
    confined : (float, float) or None
        The band (cycles/m) the elevation was confined to (:func:`confine`), whose gain
        Gd(n0)'s fit undoes (:func:`weighted_gd`); None if it was not.
    """

    start_m: float
    elevation: np.ndarray
    flagged: str | None = None
    confined: tuple[float, float] | None = None

    def end_m(self, dx: float) -> float:
        return self.start_m + (self.elevation.size - 1) * dx


def summarise(pieces: list[Piece], dx: float) -> dict:
    """Gd(n0), ISO class and IRI of several pieces of road together.

    Gd(n0) is the length-weighted mean of :func:`roadest.iso8608.fit_gd_n0` over the pieces
    of at least :data:`MIN_GD_M`; the IRI is the golden car's rectified slope (one run per
    piece) averaged over all of them.

    Returns
    -------
    dict
        ``gd_n0`` (m^3 or None), ``iso_class`` (or None), ``iri_m_per_km``, ``length_m``.
    """
    rs = np.concatenate([iri.rectified_slope(p.elevation, dx) for p in pieces])
    gd = weighted_gd([p.elevation for p in pieces], dx, [p.confined for p in pieces])
    return {
        "gd_n0": gd,
        "iso_class": None if gd is None else iso8608.classify(gd),
        "iri_m_per_km": float(1000.0 * rs.mean()),
        "length_m": float(sum((p.elevation.size - 1) * dx for p in pieces)),
    }


def weighted_gd(parts: list[np.ndarray], dx: float, confined=None) -> float | None:
    """Gd(n0) of several pieces of road together, m^3 (None if none is long enough).

    The length-weighted mean of :func:`roadest.iso8608.fit_gd_n0` over :data:`BAND` of the
    pieces of at least :data:`MIN_GD_M`; a piece confined to a band (``confined``, one band
    or None per piece, cycles/m) has the confinement's power gain undone
    (``band_gain ** 2``): confined to the road's band (1 to 50 m), an ISO road's Gd(n0) comes
    out 13 % low otherwise, as the band's upper edge is the fit band's (tests/test_confine.py).
    """
    bands = [None] * len(parts) if confined is None else list(confined)
    keep = [i for i, p in enumerate(parts) if (p.size - 1) * dx >= MIN_GD_M - 1e-9]
    if not keep:
        return None
    w = np.array([parts[i].size for i in keep], dtype=float)
    g = np.array([float(_fit_gd(parts[i], dx, bands[i])) for i in keep])
    gd = float(np.sum(w * g) / np.sum(w))
    return gd if gd > 0 and math.isfinite(gd) else None


def _fit_gd(part: np.ndarray, dx: float, band) -> float:
    gain = None if band is None else (lambda n: band_gain(n, band) ** 2)
    return float(iso8608.fit_gd_n0(part, dx, BAND, gain=gain))


def segment_records(
    pieces: list[Piece],
    dx: float,
    segment_m: float = SEGMENT_M,
    *,
    start_m: float | None = None,
    end_m: float | None = None,
) -> list[dict]:
    """The segment report: IRI, Gd(n0) and ISO class per fixed-length segment.

    Segments ``[start_m + j segment_m, start_m + (j + 1) segment_m)`` run from ``start_m``
    (default: the first piece's start) to ``end_m`` (default: the last piece's end); the last
    one may be shorter. The golden car (ASTM E1926) runs once over each piece (initialised on
    its first 11 m, as :func:`roadest.iri.iri_segments`); a segment's IRI is the mean
    rectified slope of the intervals that start inside it. Gd(n0) is fitted over the
    segment's parts of each piece (of at least :data:`MIN_GD_M`), length-weighted.

    Parameters
    ----------
    pieces : list of Piece
        Estimated (or measured) road, in distance order, not overlapping.
    dx : float
        Grid spacing, m.
    segment_m : float
        Segment length, m.
    start_m, end_m : float, optional
        Extent of the report, m.

    Returns
    -------
    list of dict
        Per segment: ``start_m``, ``end_m`` (m), ``covered_m`` (m of it estimated),
        ``iri_m_per_km``, ``gd_n0`` (m^3), ``iso_class``, ``flag`` (bool) and
        ``flag_reason`` (str or None). Missing values are None.
    """
    dx = _checks.positive("dx", dx)
    segment_m = _checks.positive("segment_m", segment_m)
    if not pieces:
        return []
    start = pieces[0].start_m if start_m is None else float(start_m)
    end = pieces[-1].end_m(dx) if end_m is None else float(end_m)
    n_seg = max(1, int(math.ceil((end - start) / segment_m - 1e-9)))
    edges = start + segment_m * np.arange(n_seg + 1)
    edges[-1] = end
    rs = [iri.rectified_slope(p.elevation, dx) for p in pieces]
    records = []
    for a, b in zip(edges[:-1], edges[1:]):
        values, parts, bands, covered, reasons = [], [], [], 0.0, []
        for p, r in zip(pieces, rs):
            pos = p.start_m + dx * np.arange(r.size)
            sel = (pos >= a - 1e-9) & (pos < b - 1e-9)
            x = p.start_m + dx * np.arange(p.elevation.size)
            inside = (x >= a - 1e-9) & (x <= b + 1e-9)
            if np.any(inside):
                covered += min(b, p.end_m(dx)) - max(a, p.start_m)
                parts.append(p.elevation[inside])
                bands.append(p.confined)
                if p.flagged and p.flagged not in reasons:
                    reasons.append(p.flagged)
            values.append(r[sel])
        v = np.concatenate(values)
        length = b - a
        covered = max(0.0, covered)
        if length < (1.0 - SHORT_TOL) * segment_m:
            reasons.insert(0, f"short: {length:.1f} m of {segment_m:g} m")
        if length - covered > 2 * dx + 1e-9:
            reasons.append(
                f"includes a stop or a stretch left out: {length - covered:.1f} m not estimated"
            )
        gd = weighted_gd(parts, dx, bands)
        records.append(
            {
                "start_m": round(float(a), 6),
                "end_m": round(float(b), 6),
                "covered_m": round(float(covered), 6),
                "iri_m_per_km": float(1000.0 * v.mean()) if v.size else None,
                "gd_n0": gd,
                "iso_class": None if gd is None else iso8608.classify(gd),
                "flag": bool(reasons),
                "flag_reason": "; ".join(reasons) if reasons else None,
            }
        )
    return records


def time_at_distance(distance: np.ndarray, time: np.ndarray, x) -> np.ndarray:
    """Time (s) at which the vehicle reached distance ``x`` (m); the first time during a stop."""
    distance = np.asarray(distance, dtype=float)
    keep = np.concatenate([[True], np.diff(distance) > 0])
    return np.interp(x, distance[keep], np.asarray(time, dtype=float)[keep])


def add_drive(records: list[dict], rec: Recording) -> list[LineString]:
    """Add each segment's mean speed and, with positions, its end positions (in place).

    Parameters
    ----------
    records : list of dict
        From :func:`segment_records`; gain ``mean_speed_m_s`` (segment length over the time
        taken, stops included) and, when ``rec`` has positions, ``start_lat``,
        ``start_lon``, ``end_lat``, ``end_lon`` (degrees); a segment across a position jump
        (:func:`roadest.conditioning.bridge_jumps`) is flagged.
    rec : Recording

    Returns
    -------
    list of LineString
        The segments' paths as ``[[lon, lat], ...]`` in order along each segment (the end
        points and the fixes between them); empty without positions.
    """
    lines = []
    for r in records:
        ta, tb = time_at_distance(rec.distance, rec.time, [r["start_m"], r["end_m"]])
        r["mean_speed_m_s"] = float((r["end_m"] - r["start_m"]) / max(tb - ta, 1e-12))
        if rec.fixes is None:
            continue
        (la, lb), (oa, ob) = rec.fixes.at([ta, tb])
        r.update(start_lat=float(la), start_lon=float(oa), end_lat=float(lb), end_lon=float(ob))
        for t0, dur, apart, _ in rec.fixes.jumps:
            if ta < t0 + dur and tb > t0:
                why = f"the positions jump {apart:.0f} m at t = {t0:.1f} s (bridged): where it lies is uncertain"
                r["flag"] = True
                r["flag_reason"] = "; ".join(x for x in (r.get("flag_reason"), why) if x)
        inner = (rec.fixes.time > ta) & (rec.fixes.time < tb)
        coords = [[float(oa), float(la)]]
        coords += [[float(o), float(a)] for o, a in zip(rec.fixes.lon[inner], rec.fixes.lat[inner])]
        coords.append([float(ob), float(lb)])
        lines.append(coords)
    return lines


def geojson(records: list[dict], lines: list[LineString]) -> dict:
    """A GeoJSON FeatureCollection (RFC 7946): one LineString Feature per segment record.

    Parameters
    ----------
    records : list of dict
        The segment records (the features' properties).
    lines : list of LineString
        Each segment's ``[[lon, lat], ...]``, as :func:`add_drive` returns.

    Returns
    -------
    dict
        Ready for :func:`json.dump`.
    """
    if len(records) != len(lines):
        raise ValueError(
            f"records and lines must match: {len(records)} records, {len(lines)} lines "
            "(GeoJSON needs positions)"
        )
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": line},
                "properties": record,
            }
            for record, line in zip(records, lines)
        ],
    }
