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


def build_roads(groups: list, tolerance_m: float) -> list:
    """Merge tracks into roads, one track after the other.

    Each track is taken in pieces of :data:`CHUNK_TOLERANCES` times ``tolerance_m``, in order;
    a piece adds what of it lies farther than ``tolerance_m`` from what the tracks before it
    added (every earlier track, and this track up to the piece before the last, so that a
    track coming back along itself is merged with its own way out). The parts one track adds
    are joined where they meet (:func:`shapely.line_merge`), never with an earlier track's
    roads, and those shorter than :data:`MIN_ROAD_M` dropped (still, no later track adds a
    road over them). So the roads of the first ``k`` tracks do not depend on any track after
    them: a track added last only appends roads.

    Parameters
    ----------
    groups : list of list of shapely.LineString
        Per track, in order, its planar lines (a line per stretch), m.
    tolerance_m : float

    Returns
    -------
    list of list of shapely.LineString
        Per track, the roads it adds, m, each digitised in the direction of its travel.
    """
    import shapely
    from shapely.ops import substring

    added: list = []
    boxes: list = []  # bounds of each added part, for the candidates of a piece
    out = []
    for lines in groups:
        first_track = len(added)
        for line in lines:
            n = max(1, int(np.ceil(line.length / (CHUNK_TOLERANCES * tolerance_m))))
            edges = np.linspace(0.0, line.length, n + 1)
            first_own = len(added)
            own_ends: list = []  # len(added) after each chunk of this line
            for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
                chunk = substring(line, a, b)
                upto = own_ends[k - 2] if k >= 2 else first_own  # all but the piece before
                new = chunk
                if upto:
                    x0, y0, x1, y1 = chunk.bounds
                    bx = np.asarray(boxes[:upto])
                    near = np.flatnonzero(
                        (bx[:, 0] <= x1 + tolerance_m) & (bx[:, 2] >= x0 - tolerance_m)
                        & (bx[:, 1] <= y1 + tolerance_m) & (bx[:, 3] >= y0 - tolerance_m)
                    )  # fmt: skip
                    if near.size:
                        cover = shapely.union_all([added[i] for i in near]).buffer(tolerance_m)
                        new = chunk.difference(cover)
                for part in getattr(new, "geoms", [new]):
                    if part.geom_type == "LineString" and not part.is_empty:
                        added.append(part)
                        boxes.append(part.bounds)
                own_ends.append(len(added))
        mine = added[first_track:]
        roads = []
        if mine:
            merged = shapely.line_merge(shapely.MultiLineString(mine))
            roads = [r for r in getattr(merged, "geoms", [merged]) if r.length >= MIN_ROAD_M]
        out.append(roads)
    return out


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
        the dict's order (:func:`build_roads`), in the local projection centred on the first.
    section_m : float
        Section length, m.
    tolerance_m : float
        Tracks within this distance of a road are that road (a lane's tolerance), m.

    Returns
    -------
    geopandas.GeoDataFrame
        ``id`` (``r<road>-<section>``, roads numbered in the order they were added),
        ``road``, ``drive`` (whose track added it), ``length_m``; LineStrings in WGS84. The
        sections of the first ``k`` drives are those of the network of those drives alone.
    """
    import geopandas as gpd
    import shapely

    crs = track_crs(tracks)
    planar = track_lines(tracks, crs)
    rows, geoms, r = [], [], 0
    for did, roads in zip(planar, build_roads(list(planar.values()), tolerance_m)):
        for road in roads:
            for s, sec in enumerate(cut_sections(road, section_m)):
                xy = shapely.get_coordinates(sec)
                la, lo = geo.to_wgs84(xy[:, 0], xy[:, 1], crs)
                rows.append({"id": f"r{r:03d}-{s:03d}", "road": r, "drive": did,
                             "length_m": round(sec.length, 3)})  # fmt: skip
                geoms.append(shapely.LineString(np.column_stack([lo, la])))
            r += 1
    columns = ["id", "road", "drive", "length_m"]
    return gpd.GeoDataFrame(rows, columns=columns, geometry=geoms, crs=geo.WGS84)


def track_crs(tracks: dict):
    """The local projection the network is built in: centred on the first drive's track (so
    that adding drives does not move it)."""
    first = next(iter(tracks.values()))
    return geo.local_crs(first["lat"].to_numpy(), first["lon"].to_numpy())


NEAR_MARGIN_M = 2.0
"""Margin on the lane tolerance for the sections a drive can match: the track lines the
network is built from cut corners of the matched points by less than this, m."""


def near_sections(net, tracks: dict, tolerance_m: float) -> dict:
    """Per drive, a digest of the sections its track comes within ``tolerance_m`` (plus
    :data:`NEAR_MARGIN_M`) of: their ids and geometries. A drive's matches can change only
    if its digest does (the workflow re-matches on it, docs/survey.md "Incremental").

    Returns
    -------
    dict
        Drive id -> SHA-256 hex digest (of nothing, for a drive near no section).
    """
    import hashlib

    import shapely

    crs = track_crs(tracks)
    local = net.to_crs(crs)
    tree = shapely.STRtree(local.geometry.to_numpy())
    ids = net["id"].to_numpy()
    wkb = shapely.to_wkb(net.geometry.to_numpy(), hex=True)
    out = {}
    for did, lines in track_lines(tracks, crs).items():
        hits = set()
        for line in lines:
            hits.update(tree.query(line, predicate="dwithin", distance=tolerance_m + NEAR_MARGIN_M))
        h = hashlib.sha256()
        for i in sorted(hits, key=lambda i: ids[i]):
            h.update(f"{ids[i]}|{wkb[i]}\n".encode())
        out[did] = h.hexdigest()
    return out
