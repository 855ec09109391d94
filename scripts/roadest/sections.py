"""Road network sections: a drive matched to the network per direction of travel, IRI per
section and direction, repeatability.

Sections are LineStrings with an ``id`` (GeoJSON or GeoPackage, :func:`roadest.geo.read_network`).
Matching (:func:`match_drive`) works in a local azimuthal equidistant projection
(:func:`roadest.geo.local_crs`) with shapely's linear referencing (:func:`roadest.geo.locate`):
each drive point goes to the nearest section within ``tolerance_m`` whose direction is within
``max_angle_deg`` of the travel or of its reverse, and the sign says the direction of travel
(+1 along the section's digitised direction, -1 against). Runs of one section and direction
become intervals; records and comparisons are per section and direction (docs/survey.md).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from . import geo, iri, iso8608
from .segments import weighted_gd

SectionError = geo.NetworkError
"""A sections file that cannot be used (:class:`roadest.geo.NetworkError`)."""


@dataclasses.dataclass(frozen=True)
class Section:
    """A road section: ``id`` and its vertices ``lon``, ``lat`` (degrees), ``properties``."""

    id: str
    lon: np.ndarray
    lat: np.ndarray
    properties: dict


def read_sections(path) -> list[Section]:
    """Read LineString sections with an ``id`` from a GeoJSON or GeoPackage file.

    Raises
    ------
    SectionError
        As :func:`roadest.geo.read_network`: unreadable, empty, not LineStrings, missing or
        repeated ids.
    """
    return sections_of(geo.read_network(path))


def sections_of(frame) -> list[Section]:
    """The :class:`Section` of each row of a network GeoDataFrame (``id``, LineString, WGS84)."""
    out = []
    for row, g in zip(frame.drop(columns="geometry").to_dict("records"), frame.geometry):
        xy = np.asarray(g.coords, dtype=float)
        out.append(Section(str(row["id"]), xy[:, 0].copy(), xy[:, 1].copy(), dict(row)))
    return out


def local_xy(lat, lon, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """East and north of (``lat0``, ``lon0``), m: the azimuthal equidistant projection there."""
    crs = geo.local_crs([lat0], [lon0])
    return geo.to_local(lat, lon, crs)


@dataclasses.dataclass(frozen=True)
class Interval:
    """A run of a drive along a section: drive distance ``start_m`` to ``end_m`` and the
    chainage (m along the section) there; ``direction`` +1 along the section, -1 against."""

    start_m: float
    end_m: float
    chainage_start_m: float
    chainage_end_m: float
    direction: int


def _track_direction(x, y, distance, base_m):
    """Unit direction of travel from the track: the displacement over +-base_m of distance."""
    ahead = np.stack([np.interp(distance + base_m, distance, v) for v in (x, y)], axis=1)
    behind = np.stack([np.interp(distance - base_m, distance, v) for v in (x, y)], axis=1)
    d = ahead - behind
    return d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]


def _runs(labels: np.ndarray, dist: np.ndarray, max_gap_m: float, min_run_m: float):
    """Runs ``(label, first, last)`` of each label (>= 0): its points split where more than
    ``max_gap_m`` of drive distance passes without one (stray points of other labels or none
    in between are bridged), runs shorter than ``min_run_m`` dropped."""
    runs = []
    for key in np.unique(labels[labels >= 0]):
        idx = np.flatnonzero(labels == key)
        cut = np.flatnonzero(np.diff(dist[idx]) > max_gap_m)
        for lo, hi in zip(np.r_[0, cut + 1], np.r_[cut, idx.size - 1]):
            if dist[idx[hi]] - dist[idx[lo]] >= min_run_m:
                runs.append((int(key), int(idx[lo]), int(idx[hi])))
    return sorted(runs, key=lambda r: r[1])


@dataclasses.dataclass(frozen=True)
class DriveMatch:
    """A drive matched to sections: ``intervals`` (section id -> list of :class:`Interval`)
    and ``section`` (per drive point, the matched section's id or None)."""

    intervals: dict
    section: list


def match_drive(
    lat,
    lon,
    heading_or_none,
    distance_m,
    sections: list[Section],
    tolerance_m: float = 15.0,
    *,
    max_angle_deg: float = 45.0,
    min_run_m: float = 20.0,
    max_gap_m: float = 20.0,
    heading_base_m: float = 10.0,
) -> DriveMatch:
    """Match each point of a drive to a section (see the module docstring).

    Parameters
    ----------
    lat, lon : array_like
        The drive's positions, degrees (one per point, e.g. per grid sample or per fix).
    heading_or_none : array_like or None
        Direction of travel, degrees clockwise from north (GPS bearing); None: from the track.
    distance_m : array_like
        Drive distance at each point, m, non-decreasing.
    sections : list of Section
        From :func:`read_sections`.
    tolerance_m : float
        Largest distance from a section, m.
    max_angle_deg : float
        Largest angle between the travel and the section (or its reverse), degrees.
    min_run_m, max_gap_m : float
        Shortest run kept, and longest stretch of unmatched points bridged inside one, m of
        drive distance.
    heading_base_m : float
        Half base of the track direction, m.

    Returns
    -------
    DriveMatch
    """
    import shapely

    lat, lon, dist = (np.asarray(v, dtype=float) for v in (lat, lon, distance_m))
    crs = geo.local_crs(
        np.concatenate([s.lat for s in sections]), np.concatenate([s.lon for s in sections])
    )
    px, py = geo.to_local(lat, lon, crs)
    if heading_or_none is None:
        travel = _track_direction(px, py, dist, heading_base_m)
    else:
        h = np.radians(np.asarray(heading_or_none, dtype=float))
        travel = np.stack([np.sin(h), np.cos(h)], axis=1)
    best = np.full(px.size, np.inf)
    labels = np.full(px.size, -1)
    chains = np.zeros((len(sections), px.size))
    cos_max = math.cos(math.radians(max_angle_deg))
    lines = [shapely.LineString(np.column_stack(geo.to_local(s.lat, s.lon, crs))) for s in sections]
    # candidate (point, section) pairs within the tolerance, from an R-tree of the sections
    pt, sec = shapely.STRtree(lines).query(
        shapely.points(px, py), predicate="dwithin", distance=tolerance_m
    )
    for j in np.unique(sec):
        i = pt[sec == j]
        d, chain, u = geo.locate(lines[j], px[i], py[i])
        c = np.sum(u * travel[i], axis=1)
        ok = (d <= tolerance_m) & (np.abs(c) >= cos_max) & (d < best[i])
        best[i[ok]] = d[ok]
        labels[i[ok]] = 2 * j + (c[ok] < 0)
        chains[j, i] = chain
    intervals: dict = {s.id: [] for s in sections}
    section = [None] * px.size
    for key, a, b in _runs(labels, dist, max_gap_m, min_run_m):
        j, direction = key // 2, -1 if key % 2 else 1
        intervals[sections[j].id].append(
            Interval(
                float(dist[a]), float(dist[b]), float(chains[j, a]), float(chains[j, b]), direction
            )
        )
        for i in range(a, b + 1):
            section[i] = sections[j].id
    return DriveMatch(intervals, section)


def section_length(section: Section) -> float:
    """Length of a section along its vertices on WGS84 (geodesics), m."""
    return float(
        np.sum(
            geo.wgs84_distance(section.lat[:-1], section.lon[:-1], section.lat[1:], section.lon[1:])
        )
    )


def _covered(intervals: list[Interval]) -> float:
    """Length of the union of the chainage ranges, m."""
    spans = sorted(
        (min(i.chainage_start_m, i.chainage_end_m), max(i.chainage_start_m, i.chainage_end_m))
        for i in intervals
    )
    total, cur = 0.0, None
    for a, b in spans:
        if cur is None or a > cur[1]:
            if cur:
                total += cur[1] - cur[0]
            cur = [a, b]
        else:
            cur[1] = max(cur[1], b)
    return total + (cur[1] - cur[0] if cur else 0.0)


DIRECTIONS = (1, -1)
"""Directions of travel: +1 along a section's digitised direction (first vertex to last), -1
against it."""
MIN_IRI_M = iri.INIT_M + iri.BASE_M
"""Shortest matched piece that gives an IRI, m (the golden car's start-up and one base)."""


def _piece(x, y, r: Interval, dx: float):
    sel = (x >= r.start_m - 1e-9) & (x <= r.end_m + 1e-9)
    return y[sel] if (np.count_nonzero(sel) - 1) * dx >= MIN_IRI_M else None


def pass_records(distance_m, elevation_m, match: DriveMatch, sections: list[Section]) -> list[dict]:
    """One record per pass: a matched run of the drive over one section in one direction.

    Parameters
    ----------
    distance_m, elevation_m : array_like
        The estimated profile on the drive's uniform distance grid, m.
    match : DriveMatch
        From :func:`match_drive` with the same distance.
    sections : list of Section

    Returns
    -------
    list of dict
        In drive order: ``id``, ``direction`` (+1 / -1), ``start_m``, ``end_m`` (drive
        distance, m), ``chainage_from_m``, ``chainage_to_m`` (m along the section, in the
        order driven), ``coverage`` (chainage covered over the section's length),
        ``iri_m_per_km`` (None for a piece under :data:`MIN_IRI_M`).
    """
    x = np.asarray(distance_m, dtype=float)
    y = np.asarray(elevation_m, dtype=float)
    dx = float(np.median(np.diff(x)))
    out = []
    for s in sections:
        length = section_length(s)
        for r in match.intervals.get(s.id, []):
            part = _piece(x, y, r, dx)
            out.append(
                {
                    "id": s.id,
                    "direction": int(r.direction),
                    "start_m": r.start_m,
                    "end_m": r.end_m,
                    "chainage_from_m": r.chainage_start_m,
                    "chainage_to_m": r.chainage_end_m,
                    "coverage": min(1.0, abs(r.chainage_end_m - r.chainage_start_m) / length),
                    "iri_m_per_km": None
                    if part is None
                    else 1000.0 * float(np.mean(iri.rectified_slope(part, dx))),
                }
            )
    return sorted(out, key=lambda r: r["start_m"])


def section_records(
    distance_m,
    elevation_m,
    match: DriveMatch,
    sections: list[Section],
    *,
    min_coverage: float = 0.9,
    confined: tuple[float, float] | None = None,
) -> list[dict]:
    """IRI, Gd(n0) and ISO class per section and direction of travel from one drive.

    Parameters
    ----------
    distance_m : array_like
        Uniform distance grid of the estimated profile (the drive's distance), m.
    elevation_m : array_like
        Elevation on it, m.
    match : DriveMatch
        From :func:`match_drive` with the same distance.
    sections : list of Section
    min_coverage : float
        Coverage below which a record is flagged, a fraction of the section's length.
    confined : (float, float), optional
        The band (cycles/m) the profile was confined to (:func:`roadest.segments.weighted_gd`
        undoes its gain in Gd(n0)).

    Returns
    -------
    list of dict
        In file order, one record per direction driven (+1 first), or one with ``direction``
        None for a section not driven: ``id``, ``direction``, ``length_m``, ``covered_m``
        (chainage covered in that direction), ``runs``, ``iri_m_per_km`` (over the matched
        pieces of at least :data:`MIN_IRI_M`; None without one), ``gd_n0``, ``iso_class``,
        ``flag``, ``flag_reason``.
    """
    x = np.asarray(distance_m, dtype=float)
    y = np.asarray(elevation_m, dtype=float)
    dx = float(np.median(np.diff(x)))
    records = []
    for s in sections:
        length = section_length(s)
        all_runs = match.intervals.get(s.id, [])
        groups = [(d, [r for r in all_runs if r.direction == d]) for d in DIRECTIONS]
        groups = [(d, g) for d, g in groups if g] or [(None, [])]
        for direction, runs in groups:
            parts = [p for r in runs if (p := _piece(x, y, r, dx)) is not None]
            rs = [iri.rectified_slope(p, dx) for p in parts]
            covered = min(_covered(runs), length)
            value = 1000.0 * float(np.mean(np.concatenate(rs))) if rs else None
            gd = weighted_gd(parts, dx, [confined] * len(parts))
            reasons = []
            if not runs:
                reasons.append("not driven")
            elif covered < min_coverage * length:
                reasons.append(f"covered {100 * covered / length:.0f} % of the section")
            if runs and value is None:
                reasons.append(f"no matched piece of {MIN_IRI_M:g} m for the IRI")
            records.append(
                {
                    "id": s.id,
                    "direction": direction,
                    "length_m": round(length, 3),
                    "covered_m": round(covered, 3),
                    "runs": len(runs),
                    "iri_m_per_km": value,
                    "gd_n0": gd,
                    "iso_class": None if gd is None else iso8608.classify(gd),
                    "flag": bool(reasons),
                    "flag_reason": "; ".join(reasons) if reasons else None,
                }
            )
    return records


def _mad_pct(values: np.ndarray, pairs) -> float:
    return 100.0 * float(np.mean([abs(a - b) for a, b in pairs])) / float(np.mean(values))


def compare_reports(reports: list[list[dict]]) -> dict:
    """Section-by-section repeatability of several drives, per direction of travel.

    Passes are compared with passes in the same direction; the differences between passes in
    opposite directions (another wheel path, another approach) are reported apart.

    Parameters
    ----------
    reports : list of list of dict
        :func:`section_records` of each drive (at least two). A record without
        ``direction`` counts as its own direction (None).

    Returns
    -------
    dict
        ``sections``: per ``(id, direction)`` with an IRI in at least two drives, ``mean``
        (m/km), ``n`` (drives), ``mad_pct`` (the mean absolute difference between every pair
        of drives, in % of the mean); ``mad_pct``: their mean; ``correlation``: per pair of
        drives ``(i, j)``, the Pearson correlation of their IRIs across the (section,
        direction) both drove (None with fewer than three); ``opposite``: per section id
        with an IRI in both directions, ``n`` (pairs of one record in each direction, any
        drives), ``mean`` and ``mad_pct`` over those pairs; ``opposite_mad_pct``: their mean.
    """
    if len(reports) < 2:
        raise ValueError(f"compare_reports needs at least two drives' records, got {len(reports)}")
    values = [
        {
            (r["id"], r.get("direction")): r["iri_m_per_km"]
            for r in rep
            if r.get("iri_m_per_km") is not None
        }
        for rep in reports
    ]
    keys = sorted(set().union(*values), key=lambda k: (str(k[0]), str(k[1])))
    per = {}
    for key in keys:
        v = np.array([d[key] for d in values if key in d])
        if v.size < 2:
            continue
        per[key] = {
            "mean": float(np.mean(v)),
            "n": int(v.size),
            "mad_pct": _mad_pct(v, itertools.combinations(v, 2)),
        }
    corr = {}
    for i, j in itertools.combinations(range(len(values)), 2):
        common = [k for k in keys if k in values[i] and k in values[j]]
        if len(common) < 3:
            corr[(i, j)] = None
            continue
        a = np.array([values[i][k] for k in common])
        b = np.array([values[j][k] for k in common])
        corr[(i, j)] = float(np.corrcoef(a, b)[0, 1])
    opposite = {}
    for sid in sorted({k[0] for k in keys}, key=str):
        fwd = [d[(sid, 1)] for d in values if (sid, 1) in d]
        bwd = [d[(sid, -1)] for d in values if (sid, -1) in d]
        if fwd and bwd:
            v = np.array(fwd + bwd)
            pairs = list(itertools.product(fwd, bwd))
            opposite[sid] = {
                "mean": float(np.mean(v)),
                "n": len(pairs),
                "mad_pct": _mad_pct(v, pairs),
            }
    mad = float(np.mean([p["mad_pct"] for p in per.values()])) if per else None
    opp = float(np.mean([p["mad_pct"] for p in opposite.values()])) if opposite else None
    return {
        "sections": per,
        "mad_pct": mad,
        "correlation": corr,
        "opposite": opposite,
        "opposite_mad_pct": opp,
    }


__all__ = [
    "DriveMatch",
    "Interval",
    "Section",
    "SectionError",
    "DIRECTIONS",
    "MIN_IRI_M",
    "compare_reports",
    "local_xy",
    "match_drive",
    "pass_records",
    "read_sections",
    "section_length",
    "section_records",
    "sections_of",
]
