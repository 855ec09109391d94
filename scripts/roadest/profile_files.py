"""Measured road profiles: reading profiler files, resampling, grade removal.

docs/modules.md (roadest.profile_files) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from . import _checks, iri

DISTANCE_UNITS = {
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
    "km": 1000.0,
    "ft": 0.3048,
    "feet": 0.3048,
    "foot": 0.3048,
    "mi": 1609.344,
    "mile": 1609.344,
    "miles": 1609.344,
}
"""Distance units and their length in metres."""
ELEVATION_UNITS = {
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
    "mm": 1e-3,
    "cm": 1e-2,
    "in": 0.0254,
    "inch": 0.0254,
    "inches": 0.0254,
    "mils": 2.54e-5,
    "ft": 0.3048,
    "feet": 0.3048,
}
"""Elevation units and their length in metres."""
MIN_LENGTH_M = iri.INIT_M + iri.BASE_M
"""Shortest profile accepted, m: the IRI's 11 m initialisation plus one slope base."""
GRADE_CUTOFF = 0.011
"""Default cut-off of :func:`remove_grade`, cycles/m (the low end of the ISO 8608 band)."""


def _unit(table: dict, unit: str, what: str, where: str) -> float:
    key = unit.strip().lower()
    if key not in table:
        raise ValueError(
            f"{where}: unknown {what} unit {unit.strip()!r}; known: {', '.join(sorted(set(table)))}"
        )
    return table[key]


def check_profile(distance, elevation, where: str = "profile") -> tuple[np.ndarray, np.ndarray]:
    """Check a profile: same length, finite, strictly increasing distance, long enough.

    Parameters
    ----------
    distance, elevation : array_like
        Distance and elevation, m, 1-D.
    where : str
        How error messages name the profile.

    Returns
    -------
    distance, elevation : ndarray
        As float arrays.
    """
    x = np.asarray(distance, dtype=float)
    y = np.asarray(elevation, dtype=float)
    if x.ndim != 1 or y.shape != x.shape:
        raise ValueError(
            f"{where}: distance and elevation must be 1-D of one length, got {x.shape} and {y.shape}"
        )
    if x.size < 3:
        raise ValueError(f"{where} has {x.size} point(s); a profile needs at least 3")
    for name, v in (("distance", x), ("elevation", y)):
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise ValueError(
                f"{where}: {name} has {bad.size} missing or non-finite value(s) (NaN), first at point {bad[0]}"
            )
    step = np.diff(x)
    if np.any(step <= 0):
        i = int(np.flatnonzero(step <= 0)[0])
        raise ValueError(
            f"{where}: distance must be strictly increasing; point {i + 1} ({x[i + 1]:g} m) does not "
            f"follow point {i} ({x[i]:g} m)"
        )
    if x[-1] - x[0] < MIN_LENGTH_M:
        raise ValueError(
            f"{where} covers {x[-1] - x[0]:.2f} m; the IRI needs at least {MIN_LENGTH_M:g} m"
        )
    return x, y


def _read_table_profile(path: Path) -> tuple[np.ndarray, np.ndarray, dict]:
    import pandas as pd

    try:
        df = (
            pd.read_parquet(path)
            if path.suffix.lower() in (".parquet", ".pq")
            else pd.read_csv(path)
        )
    except Exception as exc:  # pandas / pyarrow raise many types for unreadable files
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"cannot read profile {path}: {first}") from None
    cols = {str(c).strip().lower(): c for c in df.columns}
    found = {}
    for what in ("distance", "elevation"):
        names = [c for c in cols if c.startswith(what + "_") or c == what]
        if len(names) != 1:
            raise ValueError(
                f"profile {path} needs one '{what}_<unit>' column (e.g. {what}_m); "
                f"columns: {', '.join(map(str, df.columns))}"
            )
        name = names[0]
        unit = name[len(what) + 1 :] if "_" in name else ""
        table = DISTANCE_UNITS if what == "distance" else ELEVATION_UNITS
        if not unit:
            raise ValueError(
                f"profile {path}: column '{cols[name]}' names no unit; call it {what}_m (or another unit: "
                f"{', '.join(sorted(set(table)))})"
            )
        factor = _unit(table, unit, what, f"profile {path}, column '{cols[name]}'")
        col = pd.to_numeric(df[cols[name]], errors="coerce").to_numpy(dtype=float, na_value=np.nan)
        found[what] = (col * factor, unit)
    meta = {
        "format": "table",
        "distance_unit": found["distance"][1],
        "elevation_unit": found["elevation"][1],
        "channel": None,
        "channels": [],
    }
    return found["distance"][0], found["elevation"][0], meta


def _fields(value: str, n: int) -> list[str]:
    """Channel-wise ERD keyword value: ``n`` 8-character fields (or whitespace-separated)."""
    fixed = [value[8 * i : 8 * (i + 1)].strip() for i in range(n)]
    if all(fixed) and not value[8 * n :].strip():
        return fixed
    words = value.split()
    return words if len(words) == n else fixed


def _read_erd(path: Path, channel) -> tuple[np.ndarray, np.ndarray, dict]:
    try:
        text = path.read_text(encoding="latin-1")
    except OSError as exc:
        raise ValueError(f"cannot read profile {path}: {exc.strerror or exc}") from None
    lines = text.splitlines()
    if not lines or not lines[0].strip().upper().startswith("ERDFILEV"):
        raise ValueError(
            f"profile {path} is not an ERD file: its first line must start with ERDFILEV"
        )
    where = f"ERD file {path}"
    try:
        numbers = [float(v) for v in re.split(r"[,\s]+", lines[1].strip()) if v]
    except (IndexError, ValueError):
        raise ValueError(
            f"{where}: line 2 must hold comma-separated numbers (channels, scans, ...)"
        ) from None
    if len(numbers) < 6:
        raise ValueError(f"{where}: line 2 must hold at least 6 numbers, got {len(numbers)}")
    nchan, nscan, dx = int(numbers[0]), int(numbers[1]), numbers[5]
    if nchan < 1 or nscan < 1:
        raise ValueError(
            f"{where}: line 2 gives {nchan} channel(s) and {nscan} scan(s); both must be >= 1"
        )
    if not (math.isfinite(dx) and dx > 0):
        raise ValueError(
            f"{where}: the sample interval (6th number of line 2) must be > 0, got {dx:g} "
            "(ERD files that store distance as a channel are not read)"
        )
    keywords, end = {}, None
    for i, line in enumerate(lines[2:], start=2):
        if re.match(r"^\s*END\b", line, flags=re.IGNORECASE):
            end = i
            break
        key = line[:8].strip().upper()
        if key:
            keywords.setdefault(key, line[8:])
    if end is None:
        raise ValueError(f"{where}: no END line closes the header")
    body = "\n".join(lines[end + 1 :])
    tokens = [t for t in re.split(r"[,\s]+", body) if t]
    if not tokens and path.with_suffix(".bin").exists():
        raise ValueError(
            f"{where}: binary ERD data ({path.with_suffix('.bin').name}) is not read; export the profile as text"
        )
    try:
        data = np.array([float(t) for t in tokens])
    except ValueError:
        bad = next(t for t in tokens if not _is_number(t))
        raise ValueError(f"{where}: the data hold a value that is not a number: {bad!r}") from None
    if data.size < nchan * nscan:
        raise ValueError(
            f"{where}: line 2 announces {nscan} scans of {nchan} channel(s) ({nchan * nscan} numbers); "
            f"the data hold {data.size}"
        )
    data = data[: nchan * nscan].reshape(nscan, nchan)
    names = _fields(keywords.get("SHORTNAM", ""), nchan)
    names = [n or f"channel {i + 1}" for i, n in enumerate(names)]
    if "XUNITS" not in keywords:
        raise ValueError(f"{where}: no XUNITS line, so the distance unit is unknown")
    if "UNITSNAM" not in keywords:
        raise ValueError(f"{where}: no UNITSNAM line, so the elevation unit is unknown")
    xfactor = _unit(DISTANCE_UNITS, keywords["XUNITS"], "distance", f"{where} (XUNITS)")
    units = _fields(keywords["UNITSNAM"], nchan)
    j = _channel_index(channel, names, where)
    yfactor = _unit(ELEVATION_UNITS, units[j], "elevation", f"{where} (UNITSNAM of {names[j]})")
    meta = {
        "format": "erd",
        "title": keywords.get("TITLE", "").strip(),
        "distance_unit": keywords["XUNITS"].strip(),
        "elevation_unit": units[j],
        "channel": names[j],
        "channels": names,
        "erd_line2": numbers,
    }
    return np.arange(nscan) * dx * xfactor, data[:, j] * yfactor, meta


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _channel_index(channel, names: list[str], where: str) -> int:
    if channel is None:
        return 0
    if isinstance(channel, (int, np.integer)) or (isinstance(channel, str) and channel.isdigit()):
        k = int(channel)
        if not 1 <= k <= len(names):
            raise ValueError(f"{where}: channel must be 1 to {len(names)}, got {k}")
        return k - 1
    for i, n in enumerate(names):
        if n.lower() == str(channel).strip().lower():
            return i
    raise ValueError(f"{where}: no channel {channel!r}; channels: {', '.join(names)}")


def read_profile(path, channel=None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Read a measured longitudinal profile (CSV, Parquet or ERD; see the module docstring).

    Parameters
    ----------
    path : str or Path
        ``.csv``/``.txt``, ``.parquet`` or ``.erd``.
    channel : int or str, optional
        ERD only: the channel, by number counting from 1 or by its ``SHORTNAM`` (default:
        the first).

    Returns
    -------
    distance_m : ndarray
        Distance, m, strictly increasing.
    elevation_m : ndarray
        Elevation, m.
    meta : dict
        ``format``, ``distance_unit``, ``elevation_unit``, ``channel`` and ``channels`` (ERD
        channel names), and for ERD the ``title`` and the numbers of line 2.

    Raises
    ------
    ValueError
        A missing or unreadable file, an unknown format or unit, a non-increasing distance,
        NaN, too few points (see :data:`MIN_LENGTH_M`).
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(
            f"profile {path} does not exist" if not p.exists() else f"profile {path} is not a file"
        )
    suffix = p.suffix.lower()
    if suffix == ".erd":
        x, y, meta = _read_erd(p, channel)
    elif suffix in (".csv", ".txt", ".parquet", ".pq"):
        if channel is not None:
            raise ValueError(f"profile {path}: a channel can be chosen in ERD files only")
        x, y, meta = _read_table_profile(p)
    else:
        with p.open("rb") as fh:
            head = fh.read(8)
        if head.upper().startswith(b"ERDFILEV"):
            x, y, meta = _read_erd(p, channel)
        else:
            raise ValueError(
                f"profile {path} must be .csv, .parquet or .erd, got {suffix or 'no extension'}"
            )
    x, y = check_profile(x, y, f"profile {path}")
    return x, y, meta


def spacing(distance) -> float:
    """Grid spacing for a measured profile, m: its median step, or the largest fraction of
    it (step / k, k = 2, 3, ...) within the IRI's limit :data:`roadest.iri.MAX_DX`."""
    step = float(np.median(np.diff(np.asarray(distance, dtype=float))))
    return step / max(1, math.ceil(step / iri.MAX_DX - 1e-9))


def resample(distance, elevation, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """Resample a profile onto the uniform grid ``distance[0] + i dx`` (:func:`numpy.interp`).

    Parameters
    ----------
    distance : array_like
        Distance, m, strictly increasing.
    elevation : array_like
        Elevation, m.
    dx : float
        Grid spacing, m (> 0).

    Returns
    -------
    x, y : ndarray
        Grid distances (up to ``distance[-1]``) and elevations, m.
    """
    x, y = check_profile(distance, elevation)
    dx = _checks.positive("dx", dx)
    grid = x[0] + dx * np.arange(int(math.floor((x[-1] - x[0]) / dx + 1e-9)) + 1)
    if grid.size == x.size and np.allclose(grid, x, rtol=0, atol=1e-9 * max(dx, 1.0)):
        return grid, y.copy()
    return grid, np.interp(grid, x, y)


UNIFORM_RTOL = 1e-6
"""Steps within this fraction of the median step make a uniform profile."""


def is_uniform(distance, rtol: float = UNIFORM_RTOL) -> bool:
    """True when every step of ``distance`` is within ``rtol`` of the median step."""
    step = np.diff(np.asarray(distance, dtype=float))
    med = float(np.median(step))
    return bool(np.all(np.abs(step - med) <= rtol * med))


def segment_iri(
    distance, elevation, segment_m: float = 100.0
) -> tuple[np.ndarray, np.ndarray, str]:
    """IRI per segment of a measured profile, whatever its spacing, m/km.

    A uniform profile (:func:`is_uniform`) whose step is within the IRI's limit goes to
    :func:`roadest.iri.iri_segments` on its own points (ASTM E1926 as profilers compute it;
    unchanged); a uniform one with a longer step is resampled by :func:`resample` onto
    :func:`spacing` first, as before. Any other profile goes to the exact piecewise-linear
    method, :func:`roadest.iri.iri_segments_irregular`, on its points as measured (no
    resampling).

    Parameters
    ----------
    distance, elevation : array_like
        The profile, m (see :func:`check_profile`).
    segment_m : float
        Segment length, m.

    Returns
    -------
    edges : ndarray
        Segment boundaries, m from the first point.
    values : ndarray
        IRI per segment, m/km.
    method : str
        ``"uniform"`` (on the points), ``"uniform, resampled to <dx> m"`` or
        ``"exact piecewise-linear (irregular spacing)"``.
    """
    x, y = check_profile(distance, elevation)
    if is_uniform(x):
        dx = spacing(x)
        gx, gy = resample(x, y, dx)
        edges, values = iri.iri_segments(gy, dx, segment_m)
        step = float(np.median(np.diff(x)))
        method = (
            "uniform"
            if math.isclose(dx, step, rel_tol=1e-9)
            else f"uniform, resampled to {dx:.4g} m"
        )
        return edges, values, method
    edges, values = iri.iri_segments_irregular(x, y, segment_m)
    return edges, values, "exact piecewise-linear (irregular spacing)"


def remove_grade(
    elevation, dx: float, cutoff_cycles_per_m: float = GRADE_CUTOFF, order: int = 2
) -> np.ndarray:
    """Remove the grade and the longest undulations: a zero-phase Butterworth high-pass.

    The least-squares line (the mean grade) is subtracted, then a Butterworth high-pass of
    ``order`` at ``cutoff_cycles_per_m`` (default 0.011 cycles/m, the low end of the ISO 8608
    band) is run forward and backward (:func:`scipy.signal.sosfiltfilt`, odd extension over
    ``3 / cutoff`` metres or the whole profile, whichever is shorter, so the filter's
    start-up happens outside the profile): no phase shift, magnitude
    ``1 / (1 + (fc / n)^(2 order))`` (the square of the Butterworth gain). A constant grade
    and hills much longer than ``1 / fc`` (91 m) go; the band where the roughness lives
    stays.

    Parameters
    ----------
    elevation : array_like
        Elevation on a uniform grid, m, 1-D.
    dx : float
        Spacing, m.
    cutoff_cycles_per_m : float
        Cut-off, cycles/m (below the Nyquist ``1 / (2 dx)``).
    order : int
        Butterworth order (>= 1).

    Returns
    -------
    ndarray
        The high-passed elevation, m.
    """
    from scipy import signal

    y = _checks.finite_signal("elevation", elevation, ndim=(1,), min_length=3)
    dx = _checks.positive("dx", dx)
    fc = _checks.positive("cutoff_cycles_per_m", cutoff_cycles_per_m, upper=0.5 / dx * (1 - 1e-9))
    if int(order) != order or order < 1:
        raise ValueError(f"order must be an integer >= 1, got {order!r}")
    sos = signal.butter(int(order), fc, btype="highpass", fs=1.0 / dx, output="sos")
    pad = min(y.size - 1, int(math.ceil(3.0 / (fc * dx))))
    return signal.sosfiltfilt(sos, signal.detrend(y, type="linear"), padtype="odd", padlen=pad)


__all__ = [
    "DISTANCE_UNITS",
    "ELEVATION_UNITS",
    "check_profile",
    "is_uniform",
    "read_profile",
    "segment_iri",
    "remove_grade",
    "resample",
    "spacing",
]
