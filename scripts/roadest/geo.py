"""Geodesy and geometry of drives and road networks, from pyproj, shapely and geopandas.

Distances between fixes are geodesics on WGS84 (:class:`pyproj.Geod`); planar work (matching,
linear referencing, building a network) is done in a local azimuthal equidistant projection
centred on the data (:func:`local_crs`); networks are read and written with geopandas
(GeoJSON, GeoPackage through pyogrio). See docs/survey.md.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

WGS84_A = 6378137.0
"""WGS84 semi-major axis, m."""
WGS84_F = 1.0 / 298.257223563
"""WGS84 flattening."""
WGS84 = "EPSG:4326"
"""Longitude/latitude on WGS84, degrees (GeoJSON's CRS, RFC 7946)."""
NETWORK_SUFFIXES = {".geojson": "GeoJSON", ".json": "GeoJSON", ".gpkg": "GPKG"}
"""Network file suffixes and the OGR driver that writes them."""


class NetworkError(ValueError):
    """A network file that cannot be used: one line saying what is wrong."""


def _geod():
    from pyproj import Geod

    return Geod(ellps="WGS84")


def wgs84_distance(lat1, lon1, lat2, lon2) -> np.ndarray:
    """Geodesic distance between points on the WGS84 ellipsoid, m (:meth:`pyproj.Geod.inv`).

    Parameters
    ----------
    lat1, lon1, lat2, lon2 : array_like
        Latitudes and longitudes, degrees (broadcast together).

    Returns
    -------
    ndarray
        Distances, m (the shape of the broadcast inputs).
    """
    a = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lat1, lon1, lat2, lon2)))
    shape = a[0].shape
    p1, l1, p2, l2 = (np.ravel(v) for v in a)
    _, _, d = _geod().inv(l1, p1, l2, p2)
    return np.asarray(d, dtype=float).reshape(shape)


def bearing(lat1, lon1, lat2, lon2) -> np.ndarray:
    """Forward azimuth from point 1 to point 2, degrees clockwise from north in [0, 360)."""
    a = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lat1, lon1, lat2, lon2)))
    shape = a[0].shape
    p1, l1, p2, l2 = (np.ravel(v) for v in a)
    az, _, _ = _geod().inv(l1, p1, l2, p2)
    return (np.asarray(az, dtype=float) % 360.0).reshape(shape)


def local_crs(lat, lon):
    """An azimuthal equidistant CRS centred on the points' mean position (a :class:`pyproj.CRS`).

    Distances from the centre are exact and distortion grows as ``(r / R)^2 / 6``: 4e-6 at
    30 km from the centre, 4e-4 at 300 km (a network more than a few hundred km across should
    be cut into regions).
    """
    from pyproj import CRS

    lat, lon = np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
    lat0 = float(np.mean(lat))
    lon0 = float(np.degrees(np.angle(np.mean(np.exp(1j * np.radians(lon))))))
    return CRS.from_proj4(
        f"+proj=aeqd +lat_0={lat0:.9f} +lon_0={lon0:.9f} +datum=WGS84 +units=m +no_defs"
    )


@functools.lru_cache(maxsize=64)
def _transformer(source: str, target: str):
    from pyproj import Transformer

    return Transformer.from_crs(source, target, always_xy=True)


def to_local(lat, lon, crs) -> tuple[np.ndarray, np.ndarray]:
    """East and north in ``crs`` (m) of points given in degrees on WGS84."""
    t = _transformer(WGS84, crs.to_wkt())
    x, y = t.transform(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
    return np.asarray(x, dtype=float), np.asarray(y, dtype=float)


def to_wgs84(x, y, crs) -> tuple[np.ndarray, np.ndarray]:
    """Latitude and longitude (degrees, WGS84) of points east ``x``, north ``y`` in ``crs``."""
    t = _transformer(crs.to_wkt(), WGS84)
    lon, lat = t.transform(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)


def locate(line, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear referencing of points against a planar line (:mod:`shapely`).

    Parameters
    ----------
    line : shapely.LineString
        The line, in the points' planar CRS (m).
    x, y : array_like
        The points, m.

    Returns
    -------
    distance : ndarray
        Distance of each point from the line, m; infinite for a point whose nearest point is
        an end of the line and lies beyond it (not alongside the line).
    chainage : ndarray
        Distance along the line (from its first vertex) of each point's nearest point, m.
    direction : ndarray
        Unit tangent ``(east, north)`` of the line there, shape ``(n, 2)``.
    """
    import shapely

    pts = shapely.points(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    chain = shapely.line_locate_point(line, pts)
    dist = shapely.distance(line, pts)
    length = line.length
    step = min(0.5, 0.25 * length)
    a = shapely.get_coordinates(
        shapely.line_interpolate_point(line, np.clip(chain - step, 0, length))
    )
    b = shapely.get_coordinates(
        shapely.line_interpolate_point(line, np.clip(chain + step, 0, length))
    )
    t = b - a
    t /= np.maximum(np.linalg.norm(t, axis=1), 1e-12)[:, None]
    # nearest point at an end, with the point off the line's extension: not alongside it
    ends = shapely.get_coordinates(shapely.line_interpolate_point(line, chain))
    off = np.stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)], axis=1) - ends
    along = np.abs(np.sum(off * t, axis=1))
    beyond = ((chain <= 1e-9) | (chain >= length - 1e-9)) & (along > 1e-6 + 1e-9 * length)
    return np.where(beyond, np.inf, dist), np.asarray(chain, dtype=float), t


def read_network(path):
    """Read road sections: a GeoJSON or GeoPackage of LineStrings, each with an ``id``.

    Returns
    -------
    geopandas.GeoDataFrame
        Columns ``id`` (str) and the file's other properties; geometry in WGS84 degrees.

    Raises
    ------
    NetworkError
        Unreadable, empty, a geometry that is not a LineString of two points or more, a missing
        or repeated ``id``.
    """
    import geopandas as gpd

    p = Path(path)
    if not p.is_file():
        raise NetworkError(f"network {path} does not exist")
    try:
        df = gpd.read_file(p, engine="pyogrio")
    except Exception as exc:  # pyogrio raises its own DataSourceError and others
        raise NetworkError(f"cannot read network {path}: {exc}") from None
    if df.empty:
        raise NetworkError(f"network {path} holds no features")
    if "id" not in df.columns:
        raise NetworkError(f"network {path}: the features need an 'id' property")
    if df.crs is not None and not df.crs.equals(WGS84):
        df = df.to_crs(WGS84)
    ids = df["id"]
    if ids.isna().any():
        raise NetworkError(
            f"network {path}: feature {int(np.flatnonzero(ids.isna())[0])} has no 'id'"
        )
    df["id"] = ids.astype(str)
    dup = df["id"][df["id"].duplicated()]
    if not dup.empty:
        raise NetworkError(f"network {path}: id {dup.iloc[0]!r} is used twice")
    for sid, g in zip(df["id"], df.geometry):
        kind = None if g is None else g.geom_type
        if kind != "LineString":
            raise NetworkError(f"network {path}: feature {sid!r} is a {kind}, not a LineString")
        if len(g.coords) < 2 or g.length == 0:
            raise NetworkError(f"network {path}: feature {sid!r} needs two distinct positions")
    return df.reset_index(drop=True)


def write_network(df, path, layer: str | None = None) -> None:
    """Write a GeoDataFrame as GeoJSON or GeoPackage (by suffix), atomically.

    The layer is named ``layer`` (default: the file's stem, non-word characters as ``_``).
    """
    import re
    import warnings

    from .artifact_files import atomic_path

    suffix = Path(path).suffix.lower()
    if suffix not in NETWORK_SUFFIXES:
        raise ValueError(f"network file must end in one of {', '.join(NETWORK_SUFFIXES)}: {path}")
    with atomic_path(path) as tmp, warnings.catch_warnings():
        # the temporary name ends in .tmp, which GDAL's GeoPackage driver warns about
        warnings.filterwarnings("ignore", "The filename extension should be", RuntimeWarning)
        name = layer or re.sub(r"\W", "_", Path(path).stem)
        df.to_file(tmp, driver=NETWORK_SUFFIXES[suffix], engine="pyogrio", layer=name)


__all__ = [
    "NETWORK_SUFFIXES",
    "NetworkError",
    "WGS84",
    "WGS84_A",
    "WGS84_F",
    "bearing",
    "local_crs",
    "locate",
    "read_network",
    "to_local",
    "to_wgs84",
    "wgs84_distance",
    "write_network",
]
