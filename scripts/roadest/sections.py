"""Road network sections: a drive matched to the network, IRI per section, repeatability.

docs/modules.md (roadest.sections) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np

from . import iri, iso8608, recording


class SectionError(ValueError):
    """A sections file that cannot be used: one line saying what is wrong."""


@dataclasses.dataclass(frozen=True)
class Section:
    """A road section: ``id`` and its vertices ``lon``, ``lat`` (degrees), ``properties``."""

    id: str
    lon: np.ndarray
    lat: np.ndarray
    properties: dict


def read_sections(path) -> list[Section]:
    """Read a GeoJSON FeatureCollection of LineString sections, each with an ``id`` property.

    Raises
    ------
    SectionError
        Not JSON, not a FeatureCollection, a feature that is not a LineString of at least two
        positions, a missing or repeated ``id``.
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SectionError(f"cannot read sections {path}: {exc}") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise SectionError(f"sections {path} must be a GeoJSON FeatureCollection")
    out, seen = [], set()
    for i, f in enumerate(doc.get("features") or []):
        geom = (f or {}).get("geometry") or {}
        props = (f or {}).get("properties") or {}
        sid = props.get("id", (f or {}).get("id"))
        if sid is None:
            raise SectionError(f"sections {path}: feature {i} has no 'id' property")
        sid = str(sid)
        if sid in seen:
            raise SectionError(f"sections {path}: id {sid!r} is used twice")
        if geom.get("type") != "LineString":
            raise SectionError(
                f"sections {path}: feature {sid!r} is a {geom.get('type')}, not a LineString"
            )
        xy = np.asarray(geom.get("coordinates") or [], dtype=float)
        if xy.ndim != 2 or xy.shape[0] < 2 or xy.shape[1] < 2 or not np.all(np.isfinite(xy)):
            raise SectionError(
                f"sections {path}: feature {sid!r} needs at least two finite [lon, lat] positions"
            )
        seen.add(sid)
        out.append(Section(sid, xy[:, 0].copy(), xy[:, 1].copy(), dict(props)))
    if not out:
        raise SectionError(f"sections {path} holds no features")
    return out


def local_xy(lat, lon, lat0: float, lon0: float) -> tuple[np.ndarray, np.ndarray]:
    """East and north of (``lat0``, ``lon0``), m: equirectangular with WGS84's radii there."""
    e2 = recording.WGS84_F * (2.0 - recording.WGS84_F)
    w = math.sqrt(1.0 - e2 * math.sin(math.radians(lat0)) ** 2)
    m = recording.WGS84_A * (1.0 - e2) / w**3
    n = recording.WGS84_A / w
    lat, lon = np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
    dl = (lon - lon0 + 180.0) % 360.0 - 180.0
    return np.radians(dl) * n * math.cos(math.radians(lat0)), np.radians(lat - lat0) * m


@dataclasses.dataclass(frozen=True)
class Interval:
    """A run of a drive along a section: drive distance ``start_m`` to ``end_m`` and the
    chainage (m along the section) there; ``direction`` +1 along the section, -1 against."""

    start_m: float
    end_m: float
    chainage_start_m: float
    chainage_end_m: float
    direction: int


def _nearest(px, py, sx, sy):
    """Distance, chainage and unit direction of the nearest point of polyline (sx, sy); the
    distance is infinite for a point beyond the polyline's ends."""
    ax, ay, bx, by = sx[:-1], sy[:-1], sx[1:], sy[1:]
    dx, dy = bx - ax, by - ay
    seg = np.hypot(dx, dy)
    L2 = np.maximum(seg**2, 1e-12)
    raw = ((px[:, None] - ax) * dx + (py[:, None] - ay) * dy) / L2
    t = np.clip(raw, 0.0, 1.0)
    d = np.hypot(ax + t * dx - px[:, None], ay + t * dy - py[:, None])
    k = np.argmin(d, axis=1)
    i = np.arange(px.size)
    chain = np.concatenate([[0.0], np.cumsum(seg)])[k] + t[i, k] * seg[k]
    # beyond the section's first or last vertex: not on the section
    beyond = ((k == 0) & (raw[i, k] < 0)) | ((k == seg.size - 1) & (raw[i, k] > 1))
    u = np.stack([dx[k], dy[k]], axis=1) / np.maximum(seg[k], 1e-12)[:, None]
    return np.where(beyond, np.inf, d[i, k]), chain, u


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
    lat, lon, dist = (np.asarray(v, dtype=float) for v in (lat, lon, distance_m))
    all_lat = np.concatenate([s.lat for s in sections])
    all_lon = np.concatenate([s.lon for s in sections])
    lat0, lon0 = float(np.mean(all_lat)), float(np.mean(all_lon))
    px, py = local_xy(lat, lon, lat0, lon0)
    if heading_or_none is None:
        travel = _track_direction(px, py, dist, heading_base_m)
    else:
        h = np.radians(np.asarray(heading_or_none, dtype=float))
        travel = np.stack([np.sin(h), np.cos(h)], axis=1)
    best = np.full(px.size, np.inf)
    labels = np.full(px.size, -1)
    chains = np.zeros((len(sections), px.size))
    cos_max = math.cos(math.radians(max_angle_deg))
    for j, s in enumerate(sections):
        sx, sy = local_xy(s.lat, s.lon, lat0, lon0)
        d, chain, u = _nearest(px, py, sx, sy)
        c = np.sum(u * travel, axis=1)
        ok = (d <= tolerance_m) & (np.abs(c) >= cos_max) & (d < best)
        best[ok] = d[ok]
        labels[ok] = 2 * j + (c[ok] < 0)
        chains[j] = chain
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
    """Length of a section along its vertices on WGS84, m (:func:`recording.wgs84_distance`)."""
    return float(
        np.sum(
            recording.wgs84_distance(
                section.lat[:-1], section.lon[:-1], section.lat[1:], section.lon[1:]
            )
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


def section_records(
    distance_m,
    elevation_m,
    match: DriveMatch,
    sections: list[Section],
    *,
    min_coverage: float = 0.9,
    confined: tuple[float, float] | None = None,
) -> list[dict]:
    """IRI, Gd(n0) and ISO class per section from a profile on the drive's distance grid.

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
        Coverage below which a section is flagged, a fraction of its length.
    confined : (float, float), optional
        The band (cycles/m) the profile was confined to (:func:`roadest.recording.weighted_gd`
        undoes its gain in Gd(n0)).

    Returns
    -------
    list of dict
        Per section (in file order): ``id``, ``length_m``, ``covered_m`` (chainage covered),
        ``runs``, ``iri_m_per_km`` (the length-weighted IRI of the matched pieces of at least
        11.25 m; None without one), ``gd_n0``, ``iso_class``, ``flag``, ``flag_reason``.
    """
    x = np.asarray(distance_m, dtype=float)
    y = np.asarray(elevation_m, dtype=float)
    dx = float(np.median(np.diff(x)))
    records = []
    for s in sections:
        runs = match.intervals.get(s.id, [])
        rs, parts = [], []
        for r in runs:
            sel = (x >= r.start_m - 1e-9) & (x <= r.end_m + 1e-9)
            if (np.count_nonzero(sel) - 1) * dx >= iri.INIT_M + iri.BASE_M:
                rs.append(iri.rectified_slope(y[sel], dx))
                parts.append(y[sel])
        length = section_length(s)
        covered = min(_covered(runs), length)
        value = 1000.0 * float(np.mean(np.concatenate(rs))) if rs else None
        gd = recording.weighted_gd(parts, dx, [confined] * len(parts))
        reasons = []
        if not runs:
            reasons.append("not driven")
        elif covered < min_coverage * length:
            reasons.append(f"covered {100 * covered / length:.0f} % of the section")
        if runs and value is None:
            reasons.append(f"no matched piece of {iri.INIT_M + iri.BASE_M:g} m for the IRI")
        records.append(
            {
                "id": s.id,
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


def compare_reports(reports: list[list[dict]]) -> dict:
    """Section-by-section repeatability of several drives' section records.

    Parameters
    ----------
    reports : list of list of dict
        :func:`section_records` of each drive (at least two).

    Returns
    -------
    dict
        ``sections``: per section id driven with an IRI in at least two drives, ``mean``
        (m/km), ``n`` (drives), ``mad_pct`` (the mean absolute difference between every pair
        of drives, in % of the mean); ``mad_pct`` over all those sections (their mean);
        ``correlation``: per pair of drives ``(i, j)``, the Pearson correlation of their IRIs
        across the sections both drove (None with fewer than three).
    """
    if len(reports) < 2:
        raise ValueError(f"compare_reports needs at least two drives' records, got {len(reports)}")
    values = [
        {r["id"]: r["iri_m_per_km"] for r in rep if r.get("iri_m_per_km") is not None}
        for rep in reports
    ]
    ids = sorted(set().union(*values), key=str)
    per = {}
    for sid in ids:
        v = np.array([d[sid] for d in values if sid in d])
        if v.size < 2:
            continue
        pairs = [abs(a - b) for a, b in itertools.combinations(v, 2)]
        mean = float(np.mean(v))
        per[sid] = {"mean": mean, "n": int(v.size), "mad_pct": 100.0 * float(np.mean(pairs)) / mean}
    corr = {}
    for i, j in itertools.combinations(range(len(values)), 2):
        common = [s for s in ids if s in values[i] and s in values[j]]
        if len(common) < 3:
            corr[(i, j)] = None
            continue
        a = np.array([values[i][s] for s in common])
        b = np.array([values[j][s] for s in common])
        corr[(i, j)] = float(np.corrcoef(a, b)[0, 1])
    mad = float(np.mean([p["mad_pct"] for p in per.values()])) if per else None
    return {"sections": per, "mad_pct": mad, "correlation": corr}


__all__ = [
    "DriveMatch",
    "Interval",
    "Section",
    "SectionError",
    "compare_reports",
    "local_xy",
    "match_drive",
    "read_sections",
    "section_length",
    "section_records",
]
