"""Plots of one drive or one measured profile (the ``roadest`` command's ``--plot``), and the
ISO 8608 class bands shared with the study's figures (:mod:`roadest.report.figures`).

Every function builds a :class:`matplotlib.figure.Figure` directly (no pyplot, no global
state), so it renders with the Agg canvas on any machine and never opens a window;
:func:`save_plot` writes it atomically (:func:`roadest.artifact_files.atomic_path`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence

import matplotlib.patches
import numpy as np
from matplotlib.figure import Figure

from .. import iso8608
from ..artifact_files import atomic_path
from ..units import BAND

CLASS_COLOURS = dict(
    zip(
        iso8608.CLASSES,
        ("#1a9850", "#66bd63", "#a6d96a", "#fee08b", "#fdae61", "#f46d43", "#d73027", "#a50026"),
    )
)
"""Colour of each ISO 8608 class, green (A) to dark red (H)."""

PLOT_DPI = 150
"""Resolution of saved raster plots, dots per inch."""


def class_limits(road_class: str) -> tuple[float, float]:
    """Gd(n0) limits of an ISO 8608 class as drawn, m^3.

    :data:`roadest.iso8608.LIMITS`, with the open ends of classes A (no lower limit) and H
    (no upper limit) closed at half and twice the class's geometric mean, so every class is
    drawn as a band a factor 4 wide, like the others.
    """
    lo, hi = iso8608.LIMITS[road_class]
    gd = iso8608.GD_N0[road_class]
    return (lo if lo > 0 else gd / 2.0), (hi if math.isfinite(hi) else gd * 2.0)


def shade_iso_class(ax, n: np.ndarray, road_class: str, color, alpha: float, **kwargs) -> None:
    """Shade a class's band ``Gd(n0) (n/n0)^-2`` between its :func:`class_limits`.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    n : ndarray
        Spatial frequencies, cycles/m.
    road_class : str
        ISO 8608 class, A to H.
    color, alpha
        Fill colour and opacity.
    **kwargs
        Passed to :meth:`~matplotlib.axes.Axes.fill_between` (e.g. ``label``).
    """
    lo, hi = class_limits(road_class)
    ax.fill_between(
        n,
        iso8608.psd_level(n, lo),
        iso8608.psd_level(n, hi),
        color=color,
        alpha=alpha,
        lw=0,
        **kwargs,
    )


def iri_bars(ax, records: Sequence[Mapping]) -> None:
    """IRI per segment (m/km) as bars coloured by ISO class; flagged segments hatched."""
    seen = set()
    for r in records:
        if r["iri_m_per_km"] is None:
            continue
        ax.bar(
            r["start_m"],
            r["iri_m_per_km"],
            width=r["end_m"] - r["start_m"],
            align="edge",
            color=CLASS_COLOURS.get(r["iso_class"], "0.7"),
            edgecolor="0.3",
            linewidth=0.5,
            hatch="//" if r["flag"] else None,
        )
        seen.add(r["iso_class"])
    handles = [
        matplotlib.patches.Patch(color=CLASS_COLOURS[c], label=f"class {c}")
        for c in iso8608.CLASSES
        if c in seen
    ]
    if any(r["flag"] for r in records):
        handles.append(
            matplotlib.patches.Patch(
                facecolor="white", edgecolor="0.3", hatch="//", label="flagged"
            )
        )
    ax.legend(handles=handles, fontsize=7, loc="upper right", ncol=min(len(handles), 5))
    ax.set_ylabel("IRI (m/km)")


def _title(title: str, summary: Mapping) -> str:
    gd = summary["gd_n0"]
    return (
        f"{title}: class {summary['iso_class'] or '-'}, Gd(n0) = "
        f"{'-' if gd is None else f'{gd * 1e6:.3g}e-6'} m$^3$, IRI = {summary['iri_m_per_km']:.2f} m/km"
    )


def drive_figure(
    estimates: Sequence, records: Sequence[Mapping], summary: Mapping, title: str, dx: float
) -> Figure:
    """The estimated profile of a drive (margins grey) over its IRI per segment by class.

    Parameters
    ----------
    estimates : sequence of roadest.recording.StretchEstimate
        The estimated stretches (``k0``, ``elevation`` in m, ``report`` slice).
    records : sequence of dict
        Segment records (:func:`roadest.recording.segment_records`).
    summary : dict
        The drive's ``gd_n0`` (m^3 or None), ``iso_class``, ``iri_m_per_km``.
    title : str
        Shown before the summary.
    dx : float
        Spacing of the distance grid, m.
    """
    fig = Figure(figsize=(9, 5.2), layout="constrained")
    ax, bx = fig.subplots(2, 1, sharex=True)
    for i, e in enumerate(estimates):
        x = (e.k0 + np.arange(e.elevation.size)) * dx
        ax.plot(x, 1e3 * e.elevation, lw=0.7, color="0.65", label="margins" if i == 0 else None)
        ax.plot(
            x[e.report],
            1e3 * e.elevation[e.report],
            lw=0.8,
            color="C0",
            label="reported" if i == 0 else None,
        )
    ax.set_ylabel("elevation (mm)")
    ax.set_title(_title(title, summary), fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    iri_bars(bx, records)
    bx.set_xlabel("distance (m)")
    return fig


def profile_figure(
    x: np.ndarray,
    y: np.ndarray,
    dx: float,
    records: Sequence[Mapping],
    summary: Mapping,
    title: str,
) -> Figure:
    """A measured profile, its IRI per segment by class, and its PSD against the ISO classes.

    Parameters
    ----------
    x, y : ndarray
        Distance (m) and elevation (m) on a uniform grid of spacing ``dx`` (m).
    dx : float
        Grid spacing, m.
    records, summary, title
        As :func:`drive_figure`.
    """
    fig = Figure(figsize=(9, 7.5), layout="constrained")
    ax, bx, cx = fig.subplots(3, 1, height_ratios=(1, 1, 1.4))
    ax.plot(x, 1e3 * (y - y.mean()), lw=0.7, color="C0")
    ax.set_ylabel("elevation (mm)")
    ax.set_xlabel("distance (m)")
    ax.set_title(_title(title, summary), fontsize=9)
    iri_bars(bx, records)
    bx.set_xlim(ax.get_xlim())
    bx.set_xlabel("distance (m)")
    n, g = iso8608.psd(y, dx)
    keep = (n >= iso8608.ISO_BAND[0]) & (n <= iso8608.ISO_BAND[1])
    band = np.geomspace(*iso8608.ISO_BAND, 50)
    for c in iso8608.CLASSES:
        shade_iso_class(cx, band, c, CLASS_COLOURS[c], 0.25)
        cx.text(
            band[0] * 1.05, iso8608.psd_level(band[0], iso8608.GD_N0[c]), c, fontsize=7, va="center"
        )
    cx.loglog(n[keep], g[keep], lw=0.9, color="k", label="profile (Welch)")
    gd = summary["gd_n0"]
    if gd is not None:
        cx.loglog(
            band,
            iso8608.psd_level(band, gd),
            "--",
            lw=0.9,
            color="C3",
            label="fitted Gd(n0) (n/n0)$^{-2}$",
        )
    cx.axvspan(*BAND, color="0.5", alpha=0.08, lw=0)
    cx.set_xlabel("spatial frequency n (cycles/m)")
    cx.set_ylabel("Gd(n) (m$^3$)")
    cx.legend(fontsize=7, loc="lower left")
    return fig


def save_plot(fig: Figure, path: str | os.PathLike, dpi: float = PLOT_DPI) -> None:
    """Save ``fig`` to ``path`` (format from its suffix: .png, .pdf, .svg), atomically.

    Raises
    ------
    OSError
        The file cannot be written (nothing is left behind).
    """
    suffix = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=suffix)


__all__ = [
    "CLASS_COLOURS",
    "class_limits",
    "drive_figure",
    "iri_bars",
    "profile_figure",
    "save_plot",
    "shade_iso_class",
]
