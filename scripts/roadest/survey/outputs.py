"""The network table written as CSV, GeoJSON, GeoPackage, an HTML map (folium: sections coloured
by IRI band, a popup with the record, a legend) and a static PNG (geopandas' plot), each
atomically."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import geo
from ..artifact_files import atomic_path

IRI_BANDS = (
    (0.0, 2.0, "#1a9850"),
    (2.0, 4.0, "#a6d96a"),
    (4.0, 6.0, "#fdae61"),
    (6.0, math.inf, "#d73027"),
)
"""The map's IRI bands, m/km, and their colours (display bands, not a standard's classes)."""
NO_IRI = "#9e9e9e"
"""Colour of a record without an IRI."""
AREA_GAP_M = 1000.0
"""Parts of the network farther apart than this get panels of their own in the PNG, m."""
OFFSET_M = 4.0
"""On the maps each direction is drawn this far to the right of its travel, m."""


def band_colour(value) -> str:
    """The colour of an IRI (m/km) on the maps."""
    if value is None or not np.isfinite(value):
        return NO_IRI
    return next(c for lo, hi, c in IRI_BANDS if lo <= value < hi)


def band_label(lo: float, hi: float) -> str:
    return f"IRI >= {lo:g} m/km" if math.isinf(hi) else f"IRI {lo:g} to {hi:g} m/km"


def table_frame(network, table: pd.DataFrame):
    """The table with each section's geometry (one row per section and direction)."""
    import geopandas as gpd

    geom = dict(zip(network["id"], network.geometry))
    return gpd.GeoDataFrame(table.copy(), geometry=[geom[i] for i in table["id"]], crs=geo.WGS84)


def offset_frame(frame):
    """The frame with each direction drawn :data:`OFFSET_M` to the right of its travel."""
    import geopandas as gpd

    lat = np.concatenate([np.asarray(g.coords)[:, 1] for g in frame.geometry])
    lon = np.concatenate([np.asarray(g.coords)[:, 0] for g in frame.geometry])
    crs = geo.local_crs(lat, lon)
    local = frame.to_crs(crs)
    shifted = []
    for g, d in zip(local.geometry, frame["direction"]):
        o = g.offset_curve(-OFFSET_M * d) if d in (1, -1) else g
        if o.geom_type != "LineString":  # a tight bend can split the offset: keep the longest
            parts = [p for p in getattr(o, "geoms", []) if p.geom_type == "LineString"]
            o = max(parts, key=lambda p: p.length) if parts else g
        shifted.append(o if not o.is_empty else g)
    if not shifted:
        return frame
    return local.set_geometry(gpd.GeoSeries(shifted, crs=local.crs, index=local.index)).to_crs(
        geo.WGS84
    )


def write_csv(table: pd.DataFrame, path: str) -> None:
    with atomic_path(path) as tmp:
        table.to_csv(tmp, index=False, float_format="%.9g")


def write_html_map(frame, path: str, title: str = "roadest survey") -> None:
    """An HTML map (folium): the sections per direction coloured by IRI band, a popup with the
    record, a legend."""
    import folium

    shown = offset_frame(frame)
    b = shown.total_bounds
    m = folium.Map(tiles="OpenStreetMap", control_scale=True)
    m.fit_bounds([[b[1], b[0]], [b[3], b[2]]])
    fields = [c for c in frame.columns if c != "geometry"]
    for row, g in zip(shown[fields].to_dict("records"), shown.geometry):
        if g.is_empty:
            continue
        html = (
            "<table>"
            + "".join(
                f"<tr><th style='text-align:left'>{k}</th><td>{_fmt(v)}</td></tr>"
                for k, v in row.items()
            )
            + "</table>"
        )
        folium.PolyLine(
            [(y, x) for x, y in np.asarray(g.coords)[:, :2]],
            color=band_colour(row["iri_m_per_km"]),
            weight=5 if row["passes"] > 0 else 1,
            opacity=0.9,
            popup=folium.Popup(html, max_width=420),
            tooltip=f"{row['id']} ({row['direction']:+d}): {_fmt(row['iri_m_per_km'])} m/km",
        ).add_to(m)
    items = "".join(
        f"<div><span style='background:{c};width:18px;height:6px;display:inline-block'></span> "
        f"{band_label(lo, hi)}</div>"
        for lo, hi, c in IRI_BANDS
    )
    legend = (
        "<div style='position:fixed;bottom:24px;left:24px;z-index:9999;background:white;"
        f"padding:8px;border:1px solid #888;font:12px sans-serif'><b>{title}</b>{items}"
        f"<div><span style='background:{NO_IRI};width:18px;height:6px;display:inline-block'></span>"
        f" no IRI</div><div>each direction drawn {OFFSET_M:g} m right of its travel</div></div>"
    )
    m.get_root().html.add_child(folium.Element(legend))
    with atomic_path(path) as tmp:
        m.save(tmp)


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if not np.isfinite(v) else f"{v:.4g}"
    return "-" if v is None else str(v)


def areas(frame, gap_m: float = AREA_GAP_M) -> np.ndarray:
    """An area number per row: sections closer than ``gap_m`` to each other share one."""
    import shapely

    lat = np.concatenate([np.asarray(g.coords)[:, 1] for g in frame.geometry])
    lon = np.concatenate([np.asarray(g.coords)[:, 0] for g in frame.geometry])
    local = frame.to_crs(geo.local_crs(lat, lon)).geometry
    blobs = shapely.union_all(local.buffer(gap_m / 2).to_numpy())
    polys = list(getattr(blobs, "geoms", [blobs]))
    return np.array([next(k for k, p in enumerate(polys) if p.intersects(g)) for g in local])


def write_png_map(frame, path: str, title: str = "roadest survey") -> None:
    """A static PNG of the map (geopandas' plot through matplotlib), the same colours and
    legend; one panel per area of the network (:func:`areas`), records not driven thin grey
    beneath the driven ones."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    shown = offset_frame(frame)
    area = areas(frame)
    n = int(area.max()) + 1
    cols = min(n, 3)
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.6 * rows), dpi=120, squeeze=False)
    driven = shown["passes"].to_numpy() > 0
    for k, ax in enumerate(axes.ravel()):
        if k >= n:
            ax.set_axis_off()
            continue
        here = area == k
        part = shown[here & ~driven]
        if len(part):
            part.plot(ax=ax, color=NO_IRI, linewidth=0.8)
        part = shown[here & driven]
        if len(part):
            part.plot(ax=ax, color=[band_colour(v) for v in part["iri_m_per_km"]], linewidth=2.5)
        lat0 = float(np.mean(shown[here].total_bounds[[1, 3]]))
        ax.set_aspect(1.0 / math.cos(math.radians(lat0)))
        ax.ticklabel_format(useOffset=False)
        ax.tick_params(labelsize=7)
        ax.locator_params(axis="x", nbins=3)
        ids = sorted({i for v in shown["drive_ids"][here & driven] for i in str(v).split(",") if i})
        ax.set_title(
            f"{', '.join(ids) or 'not driven'}: {np.count_nonzero(here & driven)} records",
            fontsize=9,
        )
    handles = [Line2D([], [], color=c, lw=3, label=band_label(lo, hi)) for lo, hi, c in IRI_BANDS]
    handles.append(Line2D([], [], color=NO_IRI, lw=1, label="direction not driven"))
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(
        f"{title}: IRI per section and direction (each drawn {OFFSET_M:g} m right of its travel)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def write_all(network, table: pd.DataFrame, stem: str, title: str = "roadest survey") -> dict:
    """Write ``stem``.csv, .geojson, .gpkg, .html and .png; returns suffix -> path."""
    frame = table_frame(network, table)
    paths = {s: f"{stem}.{s}" for s in ("csv", "geojson", "gpkg", "html", "png")}
    write_csv(table, paths["csv"])
    geo.write_network(frame, paths["geojson"])
    geo.write_network(frame, paths["gpkg"])
    write_html_map(frame, paths["html"], title)
    write_png_map(frame, paths["png"], title)
    return paths
