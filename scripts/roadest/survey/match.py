"""Per drive: its passes over the network's sections, one row per pass with the section, the
direction of travel, the chainage from and to, the coverage, the IRI and Gd(n0) (stage
``matches``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import iri, sections
from ..segments import weighted_gd

STEP_M = 0.5
"""Spacing of the drive points matched to the network, m of drive distance."""


def _clip(iv: sections.Interval, lo: float, hi: float) -> sections.Interval | None:
    a, b = max(iv.start_m, lo), min(iv.end_m, hi)
    if b - a < STEP_M:
        return None
    rate = (iv.chainage_end_m - iv.chainage_start_m) / max(iv.end_m - iv.start_m, 1e-12)
    c0 = iv.chainage_start_m + rate * (a - iv.start_m)
    return sections.Interval(a, b, c0, c0 + rate * (b - a), iv.direction)


def near(network: list, frame: pd.DataFrame, margin_m: float) -> list:
    """The sections whose bounding box comes within ``margin_m`` (plus 1e-3 degrees) of the
    drive's: what a drive can match, so a drive's cost does not grow with the network."""
    pad = 1e-3 + margin_m / 111e3
    la0, la1 = frame["lat"].min() - pad, frame["lat"].max() + pad
    pad_lon = pad / max(np.cos(np.radians(frame["lat"].mean())), 0.1)
    lo0, lo1 = frame["lon"].min() - pad_lon, frame["lon"].max() + pad_lon
    return [
        s
        for s in network
        if s.lat.max() >= la0 and s.lat.min() <= la1 and s.lon.max() >= lo0 and s.lon.min() <= lo1
    ]


def match_passes(
    frame: pd.DataFrame, meta: dict, network: list, tolerance_m: float
) -> pd.DataFrame:
    """The passes of one drive's estimated profile over the sections.

    Parameters
    ----------
    frame : pandas.DataFrame
        The drive's profile (:func:`roadest.survey.estimate.estimate_profile`).
    meta : dict
        Its metadata (``dx_m``, ``confined`` per stretch).
    network : list of roadest.sections.Section
    tolerance_m : float
        Largest distance of the drive from a section, m.

    Returns
    -------
    pandas.DataFrame
        One row per pass (a run along one section in one direction within one stretch):
        ``id``, ``direction`` (+1 along the section's digitised direction, -1 against),
        ``start_m``, ``end_m`` (drive distance), ``chainage_from_m``, ``chainage_to_m``,
        ``coverage`` (of the section's length), ``iri_m_per_km``, ``gd_n0`` (None where the
        piece is too short).
    """
    dx = float(meta["dx_m"])
    rows = []
    lengths = {s.id: sections.section_length(s) for s in network}
    for k, g in frame.groupby("stretch", sort=True) if network else ():
        x = g["distance_m"].to_numpy()
        y = g["elevation_m"].to_numpy()
        at = np.append(np.arange(x[0], x[-1], STEP_M), x[-1])
        lat = np.interp(at, x, g["lat"].to_numpy())
        lon = np.interp(at, x, g["lon"].to_numpy())
        m = sections.match_drive(lat, lon, None, at, network, tolerance_m)
        band = meta["confined"][int(k)]
        for sid, runs in m.intervals.items():
            for run in runs:
                iv = _clip(run, float(x[0]), float(x[-1]))
                if iv is None:
                    continue
                sel = (x >= iv.start_m - 1e-9) & (x <= iv.end_m + 1e-9)
                piece = y[sel]
                ok = (piece.size - 1) * dx >= sections.MIN_IRI_M
                rows.append(
                    {
                        "id": sid,
                        "direction": int(iv.direction),
                        "stretch": int(k),
                        "start_m": iv.start_m,
                        "end_m": iv.end_m,
                        "chainage_from_m": iv.chainage_start_m,
                        "chainage_to_m": iv.chainage_end_m,
                        "coverage": min(
                            1.0, abs(iv.chainage_end_m - iv.chainage_start_m) / lengths[sid]
                        ),
                        "iri_m_per_km": 1000.0 * float(np.mean(iri.rectified_slope(piece, dx)))
                        if ok
                        else None,
                        "gd_n0": weighted_gd([piece], dx, [None if band is None else tuple(band)])
                        if ok
                        else None,
                    }
                )
    columns = ["id", "direction", "stretch", "start_m", "end_m", "chainage_from_m",
               "chainage_to_m", "coverage", "iri_m_per_km", "gd_n0"]  # fmt: skip
    out = pd.DataFrame.from_records(rows, columns=columns).sort_values("start_m")
    return out.astype({"iri_m_per_km": float, "gd_n0": float}).reset_index(drop=True)
