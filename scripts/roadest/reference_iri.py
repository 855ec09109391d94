"""A reference IRI per section as road agencies hold it, and the passes of a drive over it.

Three forms (:func:`read_reference`): a distance table (CSV ``start_m, end_m, iri_m_per_km``,
m from each recording's first row); a CSV of positions (``lat_start, lon_start, lat_end,
lon_end`` and the IRI, optionally ``id`` and ``direction``), each section the straight line
from its start to its end; a GeoJSON or GeoPackage of LineString sections with an ``id``, an
IRI property and optionally ``direction`` (+1: the IRI is of travel along the digitised
direction, -1: against; absent or empty: either). Sections are matched to a drive by its
positions as ``roadest estimate --sections`` does (:func:`roadest.sections.match_drive`).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from . import geo
from . import sections as sections_mod

IRI_PROPERTY = "iri_m_per_km"
"""Default name of the IRI column or property (m/km)."""
DIRECTION_PROPERTY = "direction"
"""Name of the optional direction column or property."""
POSITION_COLUMNS = ("lat_start", "lon_start", "lat_end", "lon_end")
"""The columns of a CSV of positions (degrees)."""
DISTANCE_COLUMNS = ("start_m", "end_m")
"""The columns of a distance table (m from each recording's first row)."""
TOLERANCE_M = 15.0
"""Largest distance of a drive point from its section, m."""
MIN_COVER = 0.9
"""Least share of a section's length a pass must cover to be used."""


class ReferenceError(ValueError):
    """A reference IRI file that cannot be used (the message names what is wrong)."""


@dataclasses.dataclass(frozen=True)
class Reference:
    """A reference IRI per section.

    Attributes
    ----------
    path : str
        Where it was read from.
    table : ndarray or None
        A distance table, rows ``(start_m, end_m, iri_m_per_km)``; or None, and then
    sections : list of Section or None
        The sections (``properties`` hold ``iri`` in m/km and ``direction`` +1, -1 or 0).
    """

    path: str
    table: np.ndarray | None = None
    sections: list | None = None

    @property
    def count(self) -> int:
        """Sections in the file."""
        return len(self.table) if self.table is not None else len(self.sections)


def _iri(values, path: str, column: str, ids) -> np.ndarray:
    import pandas as pd

    v = pd.to_numeric(pd.Series(list(values)), errors="coerce").to_numpy(float)
    bad = np.flatnonzero(~np.isfinite(v) | (v <= 0))
    if bad.size:
        raise ReferenceError(
            f"--reference-iri {path}: section {ids[bad[0]]!r} has {column} = "
            f"{list(values)[bad[0]]!r}; it must be a number > 0 (m/km)"
        )
    return v


def _direction(values, path: str, ids) -> np.ndarray:
    out = []
    for sid, v in zip(ids, values):
        if v is None or (isinstance(v, float) and math.isnan(v)) or v == "":
            out.append(0)
        elif str(v).strip() in ("1", "+1", "1.0", "-1", "-1.0"):
            out.append(int(float(v)))
        else:
            raise ReferenceError(
                f"--reference-iri {path}: section {sid!r} has {DIRECTION_PROPERTY} = {v!r}; "
                "it must be 1 (along the section's digitised direction), -1 (against) or empty"
            )
    return np.array(out, dtype=int)


def read_reference(path: str, iri_property: str = IRI_PROPERTY) -> Reference:
    """Read a reference IRI file in any of the three forms (module docstring).

    Raises
    ------
    ReferenceError
        A missing file, an unknown suffix, missing columns or IRI property, a value that is not
        a positive number, a bad direction, a section that is not a line.
    """
    import pandas as pd

    p = Path(path)
    if not p.is_file():
        raise ReferenceError(f"--reference-iri {path} does not exist")
    suffix = p.suffix.lower()
    if suffix in geo.NETWORK_SUFFIXES:
        try:
            frame = geo.read_network(p)
        except geo.NetworkError as exc:
            raise ReferenceError(f"--reference-iri {exc}") from None
        if iri_property not in frame.columns:
            props = ", ".join(c for c in frame.columns if c != "geometry")
            raise ReferenceError(
                f"--reference-iri {path}: its sections have no {iri_property!r} property "
                f"(they have {props}); name the IRI property with --iri-property"
            )
        ids = list(frame["id"])
        iri = _iri(frame[iri_property], path, iri_property, ids)
        dirs = _direction(
            frame[DIRECTION_PROPERTY] if DIRECTION_PROPERTY in frame.columns else [None] * len(ids),
            path, ids,
        )  # fmt: skip
        secs = sections_mod.sections_of(frame[["id", "geometry"]])
        return Reference(path, sections=_with(secs, iri, dirs))
    if suffix != ".csv":
        raise ReferenceError(
            f"--reference-iri {path} must end in .csv, {', '.join(geo.NETWORK_SUFFIXES)}"
        )
    try:
        df = pd.read_csv(p)
    except Exception as exc:  # pandas raises several types for unreadable files
        raise ReferenceError(f"cannot read --reference-iri {path}: {str(exc).splitlines()[0]}") from None  # fmt: skip
    if iri_property not in df.columns:
        raise ReferenceError(
            f"--reference-iri {path} needs an {iri_property!r} column (m/km; another name: "
            f"--iri-property); it has {', '.join(map(str, df.columns))}"
        )
    if df.empty:
        raise ReferenceError(f"--reference-iri {path} holds no sections")
    ids = [str(v) for v in df["id"]] if "id" in df.columns else [f"row {i}" for i in range(len(df))]
    iri = _iri(df[iri_property], path, iri_property, ids)
    if all(c in df.columns for c in POSITION_COLUMNS):
        pos = df[list(POSITION_COLUMNS)].apply(pd.to_numeric, errors="coerce").to_numpy(float)
        bad = np.flatnonzero(
            ~np.all(np.isfinite(pos), axis=1) | (np.abs(pos[:, [0, 2]]) > 90).any(axis=1)
            | (np.abs(pos[:, [1, 3]]) > 180).any(axis=1) | np.all(pos[:, :2] == pos[:, 2:], axis=1)
        )  # fmt: skip
        if bad.size:
            raise ReferenceError(
                f"--reference-iri {path}: section {ids[bad[0]]!r} needs lat_start, lon_start, "
                "lat_end, lon_end in degrees (|lat| <= 90, |lon| <= 180), start and end apart"
            )
        dirs = _direction(
            df[DIRECTION_PROPERTY] if DIRECTION_PROPERTY in df.columns else [None] * len(ids),
            path, ids,
        )  # fmt: skip
        secs = [
            sections_mod.Section(sid, np.array([r[1], r[3]]), np.array([r[0], r[2]]), {})
            for sid, r in zip(ids, pos)
        ]
        return Reference(path, sections=_with(secs, iri, dirs))
    if all(c in df.columns for c in DISTANCE_COLUMNS):
        v = df[list(DISTANCE_COLUMNS)].apply(pd.to_numeric, errors="coerce").to_numpy(float)
        bad = np.flatnonzero(~np.all(np.isfinite(v), axis=1) | (v[:, 1] <= v[:, 0]))
        if bad.size:
            raise ReferenceError(
                f"--reference-iri {path}: section {ids[bad[0]]!r} needs numbers with start_m < end_m"
            )
        return Reference(path, table=np.column_stack([v, iri]))
    raise ReferenceError(
        f"--reference-iri {path} needs either the columns {', '.join(DISTANCE_COLUMNS)} (m from "
        f"each recording's first row) or {', '.join(POSITION_COLUMNS)} (degrees); it has "
        f"{', '.join(map(str, df.columns))}"
    )


def _with(secs, iri, dirs) -> list:
    return [
        dataclasses.replace(s, properties={"iri": float(v), "direction": int(d)})
        for s, v, d in zip(secs, iri, dirs)
    ]


def passes(
    reference: Reference,
    distance_m,
    lat=None,
    lon=None,
    *,
    tolerance_m: float = TOLERANCE_M,
    step_m: float = 0.5,
) -> tuple[np.ndarray, list[str]]:
    """The passes of one drive over the reference's sections, in the drive's distance.

    Parameters
    ----------
    reference : Reference
    distance_m : array_like
        Distance travelled at each of the drive's samples, m, non-decreasing.
    lat, lon : array_like, optional
        Position at each sample, degrees (needed unless the reference is a distance table).
    tolerance_m : float
        Largest distance of the drive from a section, m.
    step_m : float
        Spacing of the drive points matched, m of distance.

    Returns
    -------
    table : ndarray
        Rows ``(start_m, end_m, iri_m_per_km)``: a distance table's rows within the drive, or
        each pass covering at least
        :data:`MIN_COVER` of its section, in its section's direction where it has one.
    ids : list of str
        The section of each row.
    """
    d = np.asarray(distance_m, dtype=float)
    if reference.table is not None:
        t = reference.table
        inside = np.flatnonzero((t[:, 0] >= 0.0) & (t[:, 1] <= d[-1] - d[0]))
        return t[inside].copy(), [f"row {i}" for i in inside]
    if lat is None or lon is None:
        raise ReferenceError(
            f"--reference-iri {reference.path} places its sections by position, and the drive "
            "has none (record lat and lon, e.g. a logger's location)"
        )
    grid = np.append(np.arange(d[0], d[-1], step_m), d[-1])
    keep = np.concatenate([[True], np.diff(d) > 0])
    la = np.interp(grid, d[keep], np.asarray(lat, dtype=float)[keep])
    lo = np.interp(grid, d[keep], np.asarray(lon, dtype=float)[keep])
    match = sections_mod.match_drive(la, lo, None, grid, reference.sections, tolerance_m)
    rows, ids = [], []
    for s in reference.sections:
        length = sections_mod.section_length(s)
        want = s.properties["direction"]
        for iv in match.intervals[s.id]:
            covered = abs(iv.chainage_end_m - iv.chainage_start_m)
            if covered >= MIN_COVER * length and (want == 0 or want == iv.direction):
                rows.append((iv.start_m - d[0], iv.end_m - d[0], s.properties["iri"]))
                ids.append(s.id)
    return np.array(rows, dtype=float).reshape(-1, 3), ids
