"""A network built from the drives' own tracks: roads where the tracks run, cut into sections of
``section_m``; both directions of travel share a section (docs/survey.md, "A network from the
tracks")."""

from __future__ import annotations

import numpy as np

from .. import geo

TRACK_STEP_M = 2.0
"""Spacing of the track points the roads are built from, m of drive distance."""
CHUNK_TOLERANCES = 2.0
"""Length of the pieces a track is merged in, in lane tolerances: the piece before a piece
is left out of what it is merged with, and one two tolerances long keeps its start farther
than a tolerance from the one before that."""
MIN_ROAD_M = 40.0
"""Shortest new piece of track that becomes a road, m (shorter ones are GPS scatter at the
edge of a road already built, or the stub of a junction)."""


def track_lines(tracks: dict, crs) -> dict:
    """Each drive's track as a planar LineString in ``crs`` (a piece per stretch).

    Parameters
    ----------
    tracks : dict
        Drive id -> DataFrame with ``distance_m``, ``lat``, ``lon`` and ``stretch``.
    crs : pyproj.CRS

    Returns
    -------
    dict
        Drive id -> list of shapely LineStrings, m.
    """
    import shapely

    out = {}
    for did, frame in tracks.items():
        lines = []
        for _, g in frame.groupby("stretch", sort=True):
            d = g["distance_m"].to_numpy()
            at = np.arange(d[0], d[-1], TRACK_STEP_M)
            if at.size < 2:
                continue
            lat = np.interp(at, d, g["lat"].to_numpy())
            lon = np.interp(at, d, g["lon"].to_numpy())
            x, y = geo.to_local(lat, lon, crs)
            lines.append(shapely.LineString(np.column_stack([x, y])).simplify(0.5))
        out[did] = lines
    return out


def build_roads(lines: list, tolerance_m: float) -> list:
    """Merge tracks into roads.

    Each track is taken in pieces of :data:`CHUNK_TOLERANCES` times ``tolerance_m``, in order; a piece adds what of it lies
    farther than ``tolerance_m`` from the roads so far (every earlier track, and this track up
    to the piece before the last, so that a track coming back along itself is merged with its
    own way out). The added parts are joined where they meet (:func:`shapely.line_merge`) and
    roads shorter than :data:`MIN_ROAD_M` dropped.

    Returns
    -------
    list of shapely.LineString
        The roads, m, each digitised in the direction of the first track that drove it.
    """
    import shapely
    from shapely.ops import substring

    added: list = []
    for line in lines:
        n = max(1, int(np.ceil(line.length / (CHUNK_TOLERANCES * tolerance_m))))
        edges = np.linspace(0.0, line.length, n + 1)
        first_own = len(added)
        own_ends: list = []  # len(added) after each chunk of this track
        for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            chunk = substring(line, a, b)
            upto = own_ends[k - 2] if k >= 2 else first_own  # all but the piece before
            near = added[:upto]
            new = (
                chunk if not near else chunk.difference(shapely.union_all(near).buffer(tolerance_m))
            )
            for part in getattr(new, "geoms", [new]):
                if part.geom_type == "LineString" and not part.is_empty:
                    added.append(part)
            own_ends.append(len(added))
    if not added:
        return []
    merged = shapely.line_merge(shapely.MultiLineString(added))
    roads = list(getattr(merged, "geoms", [merged]))
    return [r for r in roads if r.length >= MIN_ROAD_M]


def cut_sections(road, section_m: float) -> list:
    """A road cut into ``n = max(1, round(L / section_m))`` sections of equal length ``L / n``."""
    from shapely.ops import substring

    n = max(1, int(round(road.length / section_m)))
    edges = np.linspace(0.0, road.length, n + 1)
    return [substring(road, a, b) for a, b in zip(edges[:-1], edges[1:])]


def network_from_tracks(tracks: dict, section_m: float = 100.0, tolerance_m: float = 15.0):
    """The network of the roads the drives covered, as a GeoDataFrame of sections.

    Parameters
    ----------
    tracks : dict
        Drive id -> profile frame (``distance_m``, ``lat``, ``lon``, ``stretch``); merged in
        the order of the ids.
    section_m : float
        Section length, m.
    tolerance_m : float
        Tracks within this distance of a road are that road (a lane's tolerance), m.

    Returns
    -------
    geopandas.GeoDataFrame
        ``id`` (``r<road>-<section>``), ``road``, ``length_m``; LineStrings in WGS84.
    """
    import geopandas as gpd
    import shapely

    lat = np.concatenate([f["lat"].to_numpy() for f in tracks.values()])
    lon = np.concatenate([f["lon"].to_numpy() for f in tracks.values()])
    crs = geo.local_crs(lat, lon)
    planar = track_lines({k: tracks[k] for k in sorted(tracks)}, crs)
    roads = build_roads([ln for k in sorted(planar) for ln in planar[k]], tolerance_m)
    rows, geoms = [], []
    for r, road in enumerate(roads):
        for s, sec in enumerate(cut_sections(road, section_m)):
            xy = shapely.get_coordinates(sec)
            la, lo = geo.to_wgs84(xy[:, 0], xy[:, 1], crs)
            rows.append({"id": f"r{r:03d}-{s:03d}", "road": r, "length_m": round(sec.length, 3)})
            geoms.append(shapely.LineString(np.column_stack([lo, la])))
    return gpd.GeoDataFrame(rows, geometry=geoms, crs=geo.WGS84)
