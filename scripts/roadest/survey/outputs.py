"""The network table written as CSV, GeoJSON, GeoPackage, an HTML map (folium: sections coloured
by IRI band, a popup with the record, a legend) and a static PNG (geopandas' plot), each
atomically."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import geo
from ..io import atomic_path

IRI_BANDS = (
    (0.0, 2.0, "#1a9850"),
    (2.0, 4.0, "#a6d96a"),
    (4.0, 6.0, "#fdae61"),
    (6.0, math.inf, "#d73027"),
)
"""The map's IRI bands, m/km, and their colours (display bands, not a standard's classes)."""
NO_IRI = "#9e9e9e"
"""Colour of a record without an IRI."""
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
        table.to_csv(tmp, index=False, float_format="%.6g")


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
            weight=5,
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


def write_png_map(frame, path: str, title: str = "roadest survey") -> None:
    """A static PNG of the map (geopandas' plot through matplotlib), the same colours and legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    shown = offset_frame(frame)
    lat0 = float(np.mean(shown.total_bounds[[1, 3]]))
    fig, ax = plt.subplots(figsize=(8, 7), dpi=120)
    colours = [band_colour(v) for v in shown["iri_m_per_km"]]
    shown.plot(ax=ax, color=colours, linewidth=2.5)
    ax.set_aspect(1.0 / math.cos(math.radians(lat0)))
    ax.set_xlabel("longitude, degrees")
    ax.set_ylabel("latitude, degrees")
    ax.set_title(title)
    handles = [Line2D([], [], color=c, lw=3, label=band_label(lo, hi)) for lo, hi, c in IRI_BANDS]
    handles.append(Line2D([], [], color=NO_IRI, lw=3, label="no IRI"))
    ax.legend(handles=handles, loc="best", fontsize=8, title=f"each direction {OFFSET_M:g} m right")
    ax.ticklabel_format(useOffset=False)
    fig.tight_layout()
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
