"""Real recordings: conditioning, speed and positions, distance mapping, segments, GeoJSON.

docs/modules.md (roadest.recording) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _checks, iri, iso8608
from .units import BAND, KMH, ROAD_BAND, SENSORS

RATE_RANGE_HZ = (40.0, 2000.0)
"""The sample rates a recording may have, Hz (its median step)."""
TOP_HZ = 20.0
"""The highest frequency a phone's recording (``a1`` alone) is read up to, Hz: 40 % of
50 Hz, so that every logger from 50 Hz up gives the estimator the same band (1 cycle/m up to
20 m/s, 72 km/h)."""
"""Accepted sample rates (1 / median time step), Hz."""
JITTER = 0.10
"""Steps within this fraction of the median step count as jitter; others are reported."""
SPLINE_ORDER = 5
"""Order of the spline a recording's sensors are resampled with onto the uniform grid
(:func:`resample`; the speed is interpolated linearly)."""
MAX_GAP_STEPS = 5.0
"""A time step longer than this many median steps is a gap (an error)."""
MIN_SPEED = 2.0
"""Below this speed (m/s) the vehicle counts as stopped; those samples are left out."""
SPEED_WINDOW_S = 1.0
"""Width of the centred moving average applied to a speed derived from positions, s."""
BAND_SPEED_QUANTILE = 0.05
"""Distance quantile of the speed passed to the estimators (see the module docstring)."""
MARGIN_M = 20.0
"""Distance left out at each end of every estimated stretch (estimator transients), m."""
MIN_CENTRAL_M = 20.0
"""Shortest reported part of a stretch, m (one Welch bin at 0.05 cycles/m, IRI start-up)."""
MIN_STRETCH_M = 2 * MARGIN_M + MIN_CENTRAL_M
"""Shortest stretch between stops that is estimated, m (60 m)."""
DX_M = 0.05
"""Spacing of the distance grid the estimated road is resampled onto, m (the study's dx_m)."""
MAX_UPSAMPLE = 64
"""Largest factor by which :func:`to_distance_grid` upsamples a road in time before interpolating."""
SEGMENT_M = 100.0
"""Default reporting segment, m."""
SEGMENT_UNITS = {"m": 1.0, "mi": 1609.344}
"""Units accepted for the segment length, with their length in metres (international mile)."""
SHORT_TOL = 0.01
"""A segment shorter than ``(1 - SHORT_TOL)`` times the segment length is flagged as short."""
MIN_GD_M = 20.0
"""Shortest estimated piece of a segment that enters its Gd(n0) fit, m."""
WGS84_A = 6378137.0
"""WGS84 semi-major axis, m."""
WGS84_F = 1.0 / 298.257223563
"""WGS84 flattening."""
SPEED_COLUMNS = {"speed": 1.0, "speed_kmh": KMH}
"""Speed columns and the factor that turns them into m/s."""

LineString = list
"""A GeoJSON LineString's coordinates: ``[[lon, lat], ...]``, degrees."""


# ----------------------------------------------------------------------------- time


@dataclasses.dataclass(frozen=True)
class TimeGrid:
    """The uniform time grid a recording is resampled onto.

    Attributes
    ----------
    t0 : float
        First time, s.
    dt : float
        Step (the median of the recorded steps), s.
    n : int
        Number of grid points.
    irregular : int
        Recorded steps more than :data:`JITTER` off the median.
    resampled : bool
        False when the recorded times already are the grid (to 1e-6 of a step).
    """

    t0: float
    dt: float
    n: int
    irregular: int
    resampled: bool

    @property
    def times(self) -> np.ndarray:
        """Grid times ``t0 + i dt``, s."""
        return self.t0 + np.arange(self.n) * self.dt

    @property
    def rate_hz(self) -> float:
        """Sample rate, Hz."""
        return 1.0 / self.dt


def time_grid(
    time: np.ndarray,
    *,
    max_gap_steps: float = MAX_GAP_STEPS,
    rate_range_hz: tuple[float, float] = RATE_RANGE_HZ,
) -> TimeGrid:
    """Check a recording's time stamps and choose the uniform grid to resample onto.

    Parameters
    ----------
    time : ndarray
        Recorded times, s, finite, strictly increasing, at least 3.
    max_gap_steps : float
        Longest accepted step, in median steps.
    rate_range_hz : (float, float)
        Accepted sample rates, Hz.

    Returns
    -------
    TimeGrid

    Raises
    ------
    ValueError
        Non-increasing time (naming the row), a gap (naming its time), a rate outside the
        range.
    """
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise ValueError(f"time must hold at least 3 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ValueError(f"time has a missing or non-finite value at row {i}")
    step = np.diff(t)
    if np.any(step <= 0):
        i = int(np.flatnonzero(step <= 0)[0])
        raise ValueError(
            f"time must be strictly increasing; row {i + 1} (t = {t[i + 1]:g} s) does not follow "
            f"row {i} (t = {t[i]:g} s)"
        )
    dt = float(np.median(step))
    rate = 1.0 / dt
    lo, hi = rate_range_hz
    if not lo * (1 - 1e-9) <= rate <= hi * (1 + 1e-9):
        raise ValueError(
            f"the sample rate is {rate:.4g} Hz (median step {dt:g} s); it must be {lo:g} to "
            f"{hi:g} Hz (resample the recording into that range)"
        )
    if np.max(step) > max_gap_steps * dt:
        i = int(np.argmax(step > max_gap_steps * dt))
        raise ValueError(
            f"the recording has a gap at t = {t[i]:.6g} s: no sample for {step[i]:.4g} s (rows {i} "
            f"to {i + 1}), longer than {max_gap_steps:g} median steps ({max_gap_steps * dt:.4g} s); "
            "cut the recording at the gap and estimate the parts separately"
        )
    n = int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    irregular = int(np.count_nonzero(np.abs(step - dt) > JITTER * dt))
    exact = t.size == n and np.max(np.abs(t - (t[0] + np.arange(t.size) * dt))) <= 1e-6 * dt
    return TimeGrid(float(t[0]), dt, n, irregular, not exact)


def resample(
    time: np.ndarray, values: np.ndarray, grid: TimeGrid, order: int = SPLINE_ORDER
) -> np.ndarray:
    """Values recorded at ``time`` on the uniform grid, by an interpolating spline.

    A spline of odd ``order`` through the recorded samples
    (:func:`scipy.interpolate.make_interp_spline`), evaluated at the grid's times; ``order=1``
    is linear interpolation (:func:`numpy.interp`). Linear interpolation is a low-pass filter
    whose gain depends on where the grid falls between samples: at a fraction ``p`` of a
    step, ``|1 - p + p exp(-2 pi i f dt)|``, which is ``cos(pi f dt)`` at ``p = 1/2`` (0.31
    at 40 % of the rate, the top of the band a phone is read up to, :data:`TOP_HZ`). A
    logger's clock that runs a little off its median step moves the grid through every
    ``p`` in turn, so linear interpolation would filter the recording differently along the
    drive and more at a lower rate. The quintic spline keeps 0.84 of the amplitude there at
    worst and 0.99 at 30 % of the rate (measured; tests/test_confine.py).

    Parameters
    ----------
    time : ndarray
        Recorded times, s (strictly increasing, as :func:`time_grid` checked).
    values : ndarray
        Recorded values, any unit, same length.
    grid : TimeGrid
        The grid (its values are returned as recorded when ``grid.resampled`` is False).
    order : int
        Spline order (odd, >= 1); lowered to ``len(time) - 1`` for very short recordings.

    Returns
    -------
    ndarray
        Values at ``grid.times``, the unit of ``values``.
    """
    from scipy import interpolate

    values = np.asarray(values, dtype=float)
    if not grid.resampled:
        return values.copy()
    time = np.asarray(time, dtype=float)
    if order == 1:
        return np.interp(grid.times, time, values)
    k = min(int(order), time.size - 1)
    return interpolate.make_interp_spline(time, values, k=k)(grid.times)


def remove_offset(values: np.ndarray) -> tuple[np.ndarray, float]:
    """Remove a sensor's constant offset: ``values - mean(values)`` and the mean (its unit)."""
    values = np.asarray(values, dtype=float)
    offset = float(np.mean(values))
    return values - offset, offset


# ----------------------------------------------------------------------------- speed, positions


def wgs84_distance(lat1, lon1, lat2, lon2) -> np.ndarray:
    """Distance between nearby points on the WGS84 ellipsoid, m.

    ``d = hypot(M dphi, N cos(phi_m) dlambda)`` with the meridional and prime-vertical radii
    of curvature ``M = a (1 - e^2) / W^3``, ``N = a / W``, ``W = sqrt(1 - e^2 sin^2 phi_m)``
    at the mean latitude ``phi_m``. For steps below 1 km it agrees with the geodesic to
    better than 1e-6 relative up to 88 degrees of latitude (1e-8 at mid latitudes; checked
    against Vincenty's formulae in the tests); GPS fixes are metres apart.

    Parameters
    ----------
    lat1, lon1, lat2, lon2 : array_like
        Latitudes and longitudes, degrees (broadcast together).

    Returns
    -------
    ndarray
        Distances, m.
    """
    p1, l1, p2, l2 = (np.radians(np.asarray(v, dtype=float)) for v in (lat1, lon1, lat2, lon2))
    e2 = WGS84_F * (2.0 - WGS84_F)
    pm = 0.5 * (p1 + p2)
    w = np.sqrt(1.0 - e2 * np.sin(pm) ** 2)
    m = WGS84_A * (1.0 - e2) / w**3
    n = WGS84_A / w
    dl = (l2 - l1 + np.pi) % (2.0 * np.pi) - np.pi
    return np.hypot(m * (p2 - p1), n * np.cos(pm) * dl)


@dataclasses.dataclass(frozen=True)
class Fixes:
    """Position fixes: the rows where the recorded position changed.

    Attributes
    ----------
    time : ndarray
        Time of each fix (of the row where it first appeared), s.
    lat, lon : ndarray
        Position, degrees (WGS84).
    distance : ndarray
        Path length from the first fix, m (:func:`wgs84_distance` between successive fixes).
    """

    time: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    distance: np.ndarray

    def at(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude at times ``t`` (s), linear between fixes, held at the ends."""
        return np.interp(t, self.time, self.lat), np.interp(t, self.time, self.lon)


def position_fixes(
    time: np.ndarray, lat: np.ndarray, lon: np.ndarray, *, for_speed: bool = True
) -> Fixes:
    """Keep the rows where the position changes; path length along them on WGS84.

    Parameters
    ----------
    time : ndarray
        Row times, s, strictly increasing.
    lat, lon : ndarray
        Latitude in [-90, 90] and longitude in [-180, 180], degrees, finite.
    for_speed : bool
        The positions must give the speed, so they must change at least once.

    Returns
    -------
    Fixes

    Raises
    ------
    ValueError
        Non-finite or out-of-range coordinates (naming the row), or fewer than two distinct
        positions.
    """
    time, lat, lon = (np.asarray(v, dtype=float) for v in (time, lat, lon))
    for name, v, lim in (("lat", lat, 90.0), ("lon", lon, 180.0)):
        bad = np.flatnonzero(~np.isfinite(v) | (np.abs(v) > lim))
        if bad.size:
            raise ValueError(
                f"column '{name}' must hold finite degrees in [-{lim:g}, {lim:g}]; row {bad[0]} has {v[bad[0]]!r}"
            )
    keep = np.ones(time.size, dtype=bool)
    keep[1:] = (np.diff(lat) != 0) | (np.diff(lon) != 0)
    if for_speed and np.count_nonzero(keep) < 2:
        raise ValueError(
            "the positions (lat, lon) never change, so they give no speed; give a speed column "
            "or a constant speed"
        )
    t, p, q = time[keep], lat[keep], lon[keep]
    s = np.concatenate([[0.0], np.cumsum(wgs84_distance(p[:-1], q[:-1], p[1:], q[1:]))])
    return Fixes(t, p, q, s)


def moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average over ``width`` samples (odd; edges: the window shrinks)."""
    x = np.asarray(x, dtype=float)
    width = max(1, int(width) | 1)
    if width == 1 or x.size < 2:
        return x.copy()
    half = width // 2
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(x.size)
    lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, x.size)
    return (c[hi] - c[lo]) / (hi - lo)


def speed_from_positions(
    grid: TimeGrid, fixes: Fixes, window_s: float = SPEED_WINDOW_S
) -> np.ndarray:
    """Speed on the time grid from position fixes, m/s.

    The path length of the fixes is interpolated linearly to the grid (extended past the
    last fix at the last interval's speed), differentiated (:func:`numpy.gradient`), and
    smoothed by a centred moving average over ``window_s`` seconds.

    Parameters
    ----------
    grid : TimeGrid
        The recording's time grid.
    fixes : Fixes
        From :func:`position_fixes`.
    window_s : float
        Smoothing window, s (> 0).

    Returns
    -------
    ndarray
        Speed, m/s, >= 0, one per grid point.
    """
    window_s = _checks.positive("window_s", window_s)
    t = grid.times
    s = np.interp(t, fixes.time, fixes.distance)
    after = t > fixes.time[-1]
    if np.any(after):
        last = (fixes.distance[-1] - fixes.distance[-2]) / (fixes.time[-1] - fixes.time[-2])
        s[after] = fixes.distance[-1] + last * (t[after] - fixes.time[-1])
    v = np.gradient(s, grid.dt)
    return np.maximum(moving_average(v, int(round(window_s / grid.dt))), 0.0)


def distance_from_speed(speed: np.ndarray, dt: float) -> np.ndarray:
    """Distance travelled since the first sample, ``x(t) = integral of v dt`` (trapezoids), m."""
    from scipy.integrate import cumulative_trapezoid

    speed = np.asarray(speed, dtype=float)
    return cumulative_trapezoid(speed, dx=_checks.positive("dt", dt), initial=0.0)


def band_speed(speed: np.ndarray, quantile: float = BAND_SPEED_QUANTILE) -> float:
    """The speed below which ``quantile`` of the distance was driven, m/s.

    The samples' speeds weighted by the distance each covers (``v dt``): the distance
    quantile. It is the speed handed to the estimators (see the module docstring).
    """
    v = np.sort(np.asarray(speed, dtype=float))
    w = np.cumsum(v)
    if w[-1] <= 0:
        return 0.0
    return float(v[np.searchsorted(w, quantile * w[-1])])


# ----------------------------------------------------------------------------- recording


@dataclasses.dataclass(frozen=True)
class Recording:
    """A conditioned recording: uniform time, offset-free sensors, speed and distance.

    Attributes
    ----------
    grid : TimeGrid
        The time grid; ``grid.times`` are the samples' times, s.
    sensors : dict
        Sensor name -> values on the grid (offset removed): ``a1``, ``a2`` (m/s^2),
        ``deflection`` (m).
    offsets : dict
        Sensor name -> the removed offset (mean over the run), sensor unit.
    speed : ndarray
        Speed at each sample, m/s.
    distance : ndarray
        Distance from the first sample, m.
    speed_source : str
        Where the speed came from (``"constant"``, ``"column speed"``, ``"column speed_kmh"``,
        ``"positions"``).
    fixes : Fixes or None
        Position fixes when ``lat`` and ``lon`` were recorded.
    rows : int
        Rows in the file.
    """

    grid: TimeGrid
    sensors: dict
    offsets: dict
    speed: np.ndarray
    distance: np.ndarray
    speed_source: str
    fixes: Fixes | None
    rows: int

    @property
    def time(self) -> np.ndarray:
        """Sample times, s."""
        return self.grid.times

    @property
    def dt(self) -> float:
        """Time step, s."""
        return self.grid.dt


def column_values(df, name: str, label: str) -> np.ndarray:
    """Column ``name`` of a DataFrame as floats (NaN where empty); ``ValueError`` if not numeric."""
    import pandas as pd

    col = df[name]
    if not pd.api.types.is_numeric_dtype(col):
        converted = pd.to_numeric(col, errors="coerce")
        bad = np.flatnonzero(converted.isna() & col.notna())
        if bad.size:
            raise ValueError(
                f"column '{name}' of {label} is not numeric (row {bad[0]}: {col.iloc[bad[0]]!r})"
            )
        col = converted
    return col.to_numpy(dtype=float, na_value=np.nan)


def numeric_column(df, name: str, label: str) -> np.ndarray:
    """Column ``name`` of a DataFrame as finite floats, else ``ValueError`` naming the row."""
    values = column_values(df, name, label)
    gaps = np.flatnonzero(~np.isfinite(values))
    if gaps.size:
        raise ValueError(
            f"column '{name}' of {label} has {gaps.size} missing or non-finite value(s) (NaN gaps), "
            f"first at row {gaps[0]}; cut the recording or fill the gap before estimating"
        )
    return values


def column_speed(df, name: str, time: np.ndarray, grid: TimeGrid, label: str) -> np.ndarray:
    """The speed column ``name`` (a key of :data:`SPEED_COLUMNS`) in m/s on the time grid;
    ``ValueError`` naming the row of a missing or negative value."""
    values = column_values(df, name, label)
    missing = np.flatnonzero(~np.isfinite(values))
    if missing.size:
        raise ValueError(
            f"the speed is missing at row {missing[0]} (t = {time[missing[0]]:g} s) of "
            f"column '{name}' in {label} ({missing.size} row(s) in all); fill it or cut the "
            "recording"
        )
    negative = np.flatnonzero(values < 0)
    if negative.size:
        i = negative[0]
        raise ValueError(
            f"the speed must be >= 0; column '{name}' of {label} has {values[i]:g} at row {i} "
            f"(t = {time[i]:g} s)"
        )
    return resample(time, values * SPEED_COLUMNS[name], grid, order=1)


def condition(
    df,
    *,
    speed: float | None = None,
    speed_window_s: float = SPEED_WINDOW_S,
    label: str = "the recording",
) -> Recording:
    """Check and condition a recording table (see the module docstring for the columns).

    Parameters
    ----------
    df : pandas.DataFrame
        The recording: ``time``, ``a1`` and optionally ``a2``, ``deflection``, ``speed`` or
        ``speed_kmh``, ``lat`` and ``lon``; other columns are ignored.
    speed : float, optional
        A constant speed, m/s (> 0); an error when the table has a speed column.
    speed_window_s : float
        Smoothing window of a speed derived from positions, s.
    label : str
        How error messages name the table (e.g. its path).

    Returns
    -------
    Recording

    Raises
    ------
    ValueError
        One clear message per problem: a missing column, NaN, non-increasing time, a gap, a
        rate outside 40 Hz to 2 kHz, a negative or missing speed, a constant speed together
        with a speed column, bad positions.
    """
    columns = [str(c) for c in df.columns]
    if "time" not in columns:
        raise ValueError(
            f"{label} has no 'time' column (s); columns: {', '.join(columns) or 'none'}"
        )
    present = [s for s in SENSORS if s in columns]
    if not present:
        raise ValueError(
            f"{label} has no sensor column: expected a1 (m/s^2) and optionally a2 (m/s^2), "
            f"deflection (m); columns: {', '.join(columns)}"
        )
    speed_cols = [c for c in SPEED_COLUMNS if c in columns]
    if len(speed_cols) > 1:
        raise ValueError(f"{label} has both 'speed' (m/s) and 'speed_kmh' (km/h) columns; keep one")
    if speed is not None and speed_cols:
        raise ValueError(
            f"a constant speed ({speed:g} m/s) was given, but {label} has a '{speed_cols[0]}' "
            "column: give the speed one way only"
        )
    has_pos = [c for c in ("lat", "lon") if c in columns]
    if len(has_pos) == 1:
        other = "lon" if has_pos[0] == "lat" else "lat"
        raise ValueError(f"{label} has '{has_pos[0]}' but no '{other}' column; give both")
    if speed is None and not speed_cols and not has_pos:
        raise ValueError(
            f"{label} gives no speed: add a 'speed' (m/s) or 'speed_kmh' column, or 'lat' and "
            "'lon' positions, or give a constant speed"
        )
    time = numeric_column(df, "time", label)
    grid = time_grid(time)
    sensors, offsets = {}, {}
    for s in present:
        sensors[s], offsets[s] = remove_offset(resample(time, numeric_column(df, s, label), grid))
    fixes = None
    if has_pos:
        fixes = position_fixes(
            time,
            numeric_column(df, "lat", label),
            numeric_column(df, "lon", label),
            for_speed=speed is None and not speed_cols,
        )
    if speed is not None:
        v = np.full(grid.n, _checks.positive("speed", speed))
        source = "constant"
    elif speed_cols:
        v = column_speed(df, speed_cols[0], time, grid, label)
        source = f"column {speed_cols[0]}"
    else:
        v = speed_from_positions(grid, fixes, speed_window_s)
        source = "positions"
    return Recording(
        grid=grid,
        sensors=sensors,
        offsets=offsets,
        speed=v,
        distance=distance_from_speed(v, grid.dt),
        speed_source=source,
        fixes=fixes,
        rows=int(time.size),
    )


# ----------------------------------------------------------------------------- stretches


@dataclasses.dataclass(frozen=True)
class Stretch:
    """A run of samples between stops.

    Attributes
    ----------
    start, stop : int
        Sample indices ``[start, stop)``.
    start_m, end_m : float
        Distance at its first and last sample, m.
    start_s, end_s : float
        Time at its first and last sample, s.
    reason : str or None
        Why it is not estimated (None when it is).
    """

    start: int
    stop: int
    start_m: float
    end_m: float
    start_s: float
    end_s: float
    reason: str | None = None

    @property
    def length_m(self) -> float:
        return self.end_m - self.start_m

    @property
    def mean_speed(self) -> float:
        """Length over duration, m/s."""
        return self.length_m / max(self.end_s - self.start_s, 1e-12)


def find_stretches(
    time: np.ndarray,
    speed: np.ndarray,
    distance: np.ndarray,
    *,
    min_speed: float = MIN_SPEED,
    min_length_m: float = MIN_STRETCH_M,
) -> tuple[list[Stretch], list[dict]]:
    """Split a drive into stretches between stops.

    Parameters
    ----------
    time, speed, distance : ndarray
        Per sample: s, m/s, m.
    min_speed : float
        Samples slower than this (m/s) are stops.
    min_length_m : float
        Stretches shorter than this (m) carry a ``reason`` and are not estimated.

    Returns
    -------
    stretches : list of Stretch
        In time order.
    stops : list of dict
        ``{"start_s", "end_s", "at_m"}`` for each run of stopped samples.
    """
    moving = np.asarray(speed) >= min_speed
    edges = np.flatnonzero(np.diff(np.concatenate([[0], moving.astype(np.int8), [0]])))
    stretches = []
    for a, b in zip(edges[::2], edges[1::2]):
        st = Stretch(
            int(a),
            int(b),
            float(distance[a]),
            float(distance[b - 1]),
            float(time[a]),
            float(time[b - 1]),
        )
        if st.length_m < min_length_m:
            st = dataclasses.replace(
                st,
                reason=f"only {st.length_m:.1f} m between stops; a stretch needs {min_length_m:g} m "
                f"({MARGIN_M:g} m margins at each end plus {MIN_CENTRAL_M:g} m)",
            )
        stretches.append(st)
    stopped = np.flatnonzero(np.diff(np.concatenate([[0], (~moving).astype(np.int8), [0]])))
    stops = [
        {
            "start_s": float(time[a]),
            "end_s": float(time[b - 1]),
            "at_m": float(distance[a]),
        }
        for a, b in zip(stopped[::2], stopped[1::2])
    ]
    return stretches, stops


def grid_range(start_m: float, end_m: float, dx: float, margin_m: float = 0.0) -> tuple[int, int]:
    """Indices ``[k0, k1)`` of the grid ``x = k dx`` inside ``[start_m + margin, end_m - margin]``."""
    k0 = int(math.ceil((start_m + margin_m) / dx - 1e-9))
    k1 = int(math.floor((end_m - margin_m) / dx + 1e-9)) + 1
    return k0, max(k0, k1)


def to_distance_grid(
    distance: np.ndarray, road: np.ndarray, dx: float = DX_M
) -> tuple[int, np.ndarray]:
    """Resample a road estimated in time onto the distance grid ``x = k dx``.

    Linear interpolation from samples ``v dt`` apart attenuates wavelengths of a few times
    ``v dt`` (its gain is ``sinc^2(n v dt)``: at 100 Hz and 15 m/s, 0.15 m apart, a quarter
    of the power at 2 cycles/m, where the IRI still looks). So the road is first upsampled in
    time by the integer factor that brings the samples within ``dx / 3`` of each other
    (:func:`scipy.signal.resample_poly`, a band-limited polyphase FIR interpolator; at most
    :data:`MAX_UPSAMPLE`), then interpolated to the grid with :func:`numpy.interp`. Measured
    on a 100 Hz, a1-only recording at 15 m/s (four class C roads, ``wiener``): IRI per 100 m
    5.2 % low with linear interpolation alone, 4.0 % with the upsampling (the rest is the road
    above the recording's Nyquist, 3.3 cycles/m).

    Parameters
    ----------
    distance : ndarray
        Distance of each time sample, m, strictly increasing.
    road : ndarray
        Road at each time sample, m.
    dx : float
        Grid spacing, m.

    Returns
    -------
    k0 : int
        Grid index of the first value (its distance is ``k0 dx``).
    values : ndarray
        The road at ``(k0 + j) dx`` for every grid point within ``distance``, m.
    """
    from scipy import signal

    distance = np.asarray(distance, dtype=float)
    road = np.asarray(road, dtype=float)
    up = min(MAX_UPSAMPLE, max(1, int(math.ceil(np.max(np.diff(distance)) / (dx / 3) - 1e-9))))
    if up > 1:
        n = (distance.size - 1) * up + 1
        mean = road.mean()
        road = signal.resample_poly(road - mean, up, 1)[:n] + mean
        distance = np.interp(np.arange(n) / up, np.arange(distance.size), distance)
    k0, k1 = grid_range(float(distance[0]), float(distance[-1]), dx)
    return k0, np.interp(np.arange(k0, k1) * dx, distance, road)


@dataclasses.dataclass
class StretchEstimate:
    """The road estimated over one stretch.

    Attributes
    ----------
    stretch : Stretch
    k0 : int
        Grid index of ``elevation[0]``.
    elevation : ndarray
        Estimated road on the distance grid over the whole stretch (margins included), m,
        mean removed.
    report : slice
        The part of ``elevation`` outside the margins (what the report uses).
    band_speed : float
        The speed handed to the estimator, m/s.
    info : dict
        The estimator's diagnostics (scalars).
    confined : (float, float) or None
        The band (cycles/m) ``elevation`` was confined to in distance (:func:`confine`).
    """

    stretch: Stretch
    k0: int
    elevation: np.ndarray
    report: slice
    band_speed: float
    info: dict
    confined: tuple[float, float] | None = None


def confine(signals: dict[str, np.ndarray], step: float, band: tuple[float, float]) -> dict:
    """Band-limit signals to ``band`` with a zero-phase filter whose gain does not depend on
    the sampling rate.

    The gain is that of a 4th-order analog Butterworth band-pass run forwards and backwards,
    ``|B(f)|^2`` (:func:`scipy.signal.butter` with ``analog=True``, evaluated by
    :func:`scipy.signal.freqs`; an 8th-order roll-off, no delay), applied to the FFT of each
    signal extended by its mirror image (as ``wiener`` extends a run, so that the periodic
    FFT sees no jump at the ends). Its upper edge is held below 40 % of the sampling rate
    (what a logger's anti-alias filter leaves). A digital Butterworth (bilinear transform,
    :func:`scipy.signal.sosfiltfilt`) would move its knee with the rate: with the upper edge
    at 20 Hz it keeps 0.75 of an 18 Hz tone at 99.6 Hz and 0.95 at 49.8 Hz, and its start and end
    transients last a number of samples, not of seconds; the same drive logged at two rates
    would then be confined differently at the top of the band, where a phone's estimated road
    holds much of its IRI (tests/test_confine.py).

    Parameters
    ----------
    signals : dict of ndarray
        Signals sampled every ``step``, each of shape ``(n,)``.
    step : float
        Sample spacing: s for signals in time (``band`` in Hz), m for a profile in distance
        (``band`` in cycles/m).
    band : (float, float)
        Lower and upper edge, in the inverse unit of ``step``.

    Returns
    -------
    dict of ndarray
        The band-limited signals, mean removed.
    """
    import scipy.fft

    low, high = float(band[0]), min(float(band[1]), 0.4 / step)
    if not 0.0 < low < high:
        raise ValueError(f"the band {band} must have 0 < low < high <= 0.4 / step = {0.4 / step:g}")
    out, gains = {}, {}  # the gain once per length
    for k, v in signals.items():
        v = np.asarray(v, dtype=float)
        v = v - np.mean(v)
        n = v.size
        if n not in gains:
            gains[n] = band_gain(scipy.fft.rfftfreq(2 * n, step), (low, high))
        mirrored = np.concatenate([v, v[::-1]])
        out[k] = scipy.fft.irfft(scipy.fft.rfft(mirrored) * gains[n], 2 * n)[:n]
    return out


def band_gain(f: np.ndarray, band: tuple[float, float], order: int = 4) -> np.ndarray:
    """The zero-phase gain ``|B(f)|^2`` of an analog Butterworth band-pass run forwards and
    backwards: the same at every sampling rate (:func:`confine`).

    Parameters
    ----------
    f : ndarray
        Frequencies, in the unit of ``band`` (Hz, or cycles/m).
    band : (float, float)
        Lower and upper edge (-6 dB each after the two passes).
    order : int
        Order of each pass (:func:`scipy.signal.butter` with ``analog=True``).

    Returns
    -------
    ndarray
        The gain, 0 to 1, of ``f``'s shape.
    """
    from scipy import signal

    b, a = signal.butter(order, (2 * np.pi * band[0], 2 * np.pi * band[1]), "bandpass", analog=True)
    return np.abs(signal.freqs(b, a, 2 * np.pi * np.asarray(f, dtype=float))[1]) ** 2


def signal_band(
    band: tuple[float, float], speed: np.ndarray, dt: float, sensors, top: bool = True
) -> tuple[float, float]:
    """The band in time, Hz, that holds a road's wavenumber ``band`` at a stretch's speeds.

    From ``band[0]`` times the stretch's low speed (its 5 % quantile) to ``band[1]`` times
    its high speed (95 %). With the wheel's sensors recorded (``a2`` or ``deflection``) the
    upper edge is not applied (``inf``): above the road's band they hold the wheel's
    resonance, from which an estimator such as ``adaptive`` identifies the car, and the
    estimate is still confined in distance afterwards. With ``a1`` alone (a phone) the upper
    edge keeps what the logger records of the engine and the holder out of the estimate,
    unless ``top`` is False (an estimator that identifies the car from the wheel's resonance
    and reads the sensor's noise floor above the band, such as ``adaptive``).

    Parameters
    ----------
    band : (float, float)
        Wavenumber band, cycles/m.
    speed : ndarray
        The stretch's speed, m/s.
    sensors : iterable of str
        The recorded sensors.
    top : bool
        Apply the upper edge with ``a1`` alone.

    Returns
    -------
    (float, float)
        Lower and upper edge, Hz (the upper may be ``inf``).
    """
    low = band[0] * band_speed(speed)
    if not top or set(sensors) - {"a1"}:
        return low, math.inf
    return low, min(band[1] * band_speed(speed, 1.0 - BAND_SPEED_QUANTILE), TOP_HZ)


def estimate_drive(
    rec: Recording,
    name: str,
    car,
    *,
    dx: float = DX_M,
    margin_m: float = MARGIN_M,
    min_speed: float = MIN_SPEED,
    band: tuple[float, float] | None = ROAD_BAND,
    signal_top: bool = True,
    **options,
) -> tuple[list[StretchEstimate], list[Stretch], list[dict]]:
    """Estimate the road over every stretch between stops and map it to distance.

    The estimate is confined to ``band`` (:func:`confine`): the recorded signals in time, at
    the stretch's speeds, before the estimator sees them, and the estimated road in distance.

    Parameters
    ----------
    rec : Recording
        From :func:`condition`.
    name : str
        A blind estimator (:data:`roadest.estimators.NAMES`).
    car : roadest.vehicle.QuarterCar
        The nominal vehicle.
    dx : float
        Distance grid spacing, m.
    margin_m : float
        Left out at each end of each stretch, m.
    min_speed : float
        Stop threshold, m/s.
    band : (float, float) or None
        Wavenumber band the estimate is confined to, cycles/m (default
        :data:`roadest.units.ROAD_BAND`); None leaves the signals and the road as they are.
    signal_top : bool
        Confine ``a1`` alone above as well as below (:func:`signal_band`'s ``top``).
    **options
        Passed to the estimator.

    Returns
    -------
    estimates : list of StretchEstimate
        One per estimated stretch.
    skipped : list of Stretch
        Stretches not estimated, each with its ``reason`` (too short, or the estimator
        refused them).
    stops : list of dict
        As :func:`find_stretches`.
    """
    from . import estimators

    def one(st: Stretch, part: slice):
        observed = {s: v[part] for s, v in rec.sensors.items()}
        d = rec.distance[part]
        central = (d >= st.start_m + margin_m) & (d <= st.end_m - margin_m)
        vb = band_speed(rec.speed[part][central])
        if band is not None:
            observed = confine(
                observed,
                rec.dt,
                signal_band(band, rec.speed[part][central], rec.dt, observed, signal_top),
            )
        road, info = estimators.estimate_with_info(name, observed, rec.dt, vb, car, **options)
        k0, elevation = to_distance_grid(d, road, dx)
        if band is not None:
            elevation = confine({"road": elevation}, dx, band)["road"]
        info = {k: np.asarray(v).item() for k, v in info.items() if np.ndim(v) == 0}
        return k0, elevation, vb, info, None if band is None else tuple(band)

    return drive_stretches(
        rec, one, "the estimator refused it", dx=dx, margin_m=margin_m, min_speed=min_speed
    )


def drive_stretches(
    rec: Recording,
    estimate,
    refused: str,
    *,
    dx: float = DX_M,
    margin_m: float = MARGIN_M,
    min_speed: float = MIN_SPEED,
) -> tuple[list[StretchEstimate], list[Stretch], list[dict]]:
    """Every stretch between stops of a recording, estimated by ``estimate``.

    Parameters
    ----------
    rec : Recording
        From :func:`condition`.
    estimate : callable
        ``estimate(stretch, part) -> (k0, elevation, speed, info, confined)``: the road over
        the stretch (rows ``part`` of the recording) on the distance grid from index ``k0``
        (m), the speed it was estimated at (m/s), diagnostics (scalars) and the band
        (cycles/m) the road was confined to in distance (or None); a ``ValueError`` leaves the
        stretch out.
    refused : str
        The reason given for a stretch ``estimate`` refused, before its message.
    dx, margin_m, min_speed : float
        Grid spacing (m), what is left out at each end of a stretch (m), the stop threshold
        (m/s).

    Returns
    -------
    As :func:`estimate_drive` (each road with its mean removed).
    """
    stretches, stops = find_stretches(
        rec.time,
        rec.speed,
        rec.distance,
        min_speed=min_speed,
        min_length_m=2 * margin_m + MIN_CENTRAL_M,
    )
    done, skipped = [], []
    for st in stretches:
        if st.reason is not None:
            skipped.append(st)
            continue
        try:
            k0, elevation, speed, info, confined = estimate(st, slice(st.start, st.stop))
        except ValueError as exc:
            skipped.append(dataclasses.replace(st, reason=f"{refused}: {exc}"))
            continue
        r0, r1 = grid_range(st.start_m, st.end_m, dx, margin_m)
        report = slice(r0 - k0, r1 - k0)
        done.append(
            StretchEstimate(st, k0, elevation - elevation.mean(), report, speed, info, confined)
        )
    return done, skipped, stops


# ----------------------------------------------------------------------------- segments


def segment_length(value: float, unit: str = "m") -> float:
    """Segment length in metres from a value and its unit (``"m"`` or ``"mi"``).

    Raises
    ------
    ValueError
        An unknown unit (naming the allowed ones) or a value that is not > 0.
    """
    if unit not in SEGMENT_UNITS:
        raise ValueError(f"segment unit must be one of {', '.join(SEGMENT_UNITS)}, got {unit!r}")
    return _checks.positive("segment length", value) * SEGMENT_UNITS[unit]


@dataclasses.dataclass(frozen=True)
class Piece:
    """A stretch of road on the distance grid ``x = start_m + i dx``.

    Attributes
    ----------
    start_m : float
        Distance of ``elevation[0]``, m.
    elevation : ndarray
        Elevation, m.
    flagged : str or None
        A reason carried into every segment that uses this piece (e.g. the estimator
        flagged it).
    confined : (float, float) or None
        The band (cycles/m) the elevation was confined to (:func:`confine`), whose gain
        Gd(n0)'s fit undoes (:func:`weighted_gd`); None if it was not.
    """

    start_m: float
    elevation: np.ndarray
    flagged: str | None = None
    confined: tuple[float, float] | None = None

    def end_m(self, dx: float) -> float:
        return self.start_m + (self.elevation.size - 1) * dx


def summarise(pieces: list[Piece], dx: float) -> dict:
    """Gd(n0), ISO class and IRI of several pieces of road together.

    Gd(n0) is the length-weighted mean of :func:`roadest.iso8608.fit_gd_n0` over the pieces
    of at least :data:`MIN_GD_M`; the IRI is the golden car's rectified slope (one run per
    piece) averaged over all of them.

    Returns
    -------
    dict
        ``gd_n0`` (m^3 or None), ``iso_class`` (or None), ``iri_m_per_km``, ``length_m``.
    """
    rs = np.concatenate([iri.rectified_slope(p.elevation, dx) for p in pieces])
    gd = weighted_gd([p.elevation for p in pieces], dx, [p.confined for p in pieces])
    return {
        "gd_n0": gd,
        "iso_class": None if gd is None else iso8608.classify(gd),
        "iri_m_per_km": float(1000.0 * rs.mean()),
        "length_m": float(sum((p.elevation.size - 1) * dx for p in pieces)),
    }


def weighted_gd(parts: list[np.ndarray], dx: float, confined=None) -> float | None:
    """Gd(n0) of several pieces of road together, m^3 (None if none is long enough).

    The length-weighted mean of :func:`roadest.iso8608.fit_gd_n0` over :data:`BAND` of the
    pieces of at least :data:`MIN_GD_M`; a piece confined to a band (``confined``, one band
    or None per piece, cycles/m) has the confinement's power gain undone
    (``band_gain ** 2``): confined to the road's band (1 to 50 m), an ISO road's Gd(n0) comes
    out 13 % low otherwise, as the band's upper edge is the fit band's (tests/test_confine.py).
    """
    bands = [None] * len(parts) if confined is None else list(confined)
    keep = [i for i, p in enumerate(parts) if (p.size - 1) * dx >= MIN_GD_M - 1e-9]
    if not keep:
        return None
    w = np.array([parts[i].size for i in keep], dtype=float)
    g = np.array([float(_fit_gd(parts[i], dx, bands[i])) for i in keep])
    gd = float(np.sum(w * g) / np.sum(w))
    return gd if gd > 0 and math.isfinite(gd) else None


def _fit_gd(part: np.ndarray, dx: float, band) -> float:
    gain = None if band is None else (lambda n: band_gain(n, band) ** 2)
    return float(iso8608.fit_gd_n0(part, dx, BAND, gain=gain))


def segment_records(
    pieces: list[Piece],
    dx: float,
    segment_m: float = SEGMENT_M,
    *,
    start_m: float | None = None,
    end_m: float | None = None,
) -> list[dict]:
    """The segment report: IRI, Gd(n0) and ISO class per fixed-length segment.

    Segments ``[start_m + j segment_m, start_m + (j + 1) segment_m)`` run from ``start_m``
    (default: the first piece's start) to ``end_m`` (default: the last piece's end); the last
    one may be shorter. The golden car (ASTM E1926) runs once over each piece (initialised on
    its first 11 m, as :func:`roadest.iri.iri_segments`); a segment's IRI is the mean
    rectified slope of the intervals that start inside it. Gd(n0) is fitted over the
    segment's parts of each piece (of at least :data:`MIN_GD_M`), length-weighted.

    Parameters
    ----------
    pieces : list of Piece
        Estimated (or measured) road, in distance order, not overlapping.
    dx : float
        Grid spacing, m.
    segment_m : float
        Segment length, m.
    start_m, end_m : float, optional
        Extent of the report, m.

    Returns
    -------
    list of dict
        Per segment: ``start_m``, ``end_m`` (m), ``covered_m`` (m of it estimated),
        ``iri_m_per_km``, ``gd_n0`` (m^3), ``iso_class``, ``flag`` (bool) and
        ``flag_reason`` (str or None). Missing values are None.
    """
    dx = _checks.positive("dx", dx)
    segment_m = _checks.positive("segment_m", segment_m)
    if not pieces:
        return []
    start = pieces[0].start_m if start_m is None else float(start_m)
    end = pieces[-1].end_m(dx) if end_m is None else float(end_m)
    n_seg = max(1, int(math.ceil((end - start) / segment_m - 1e-9)))
    edges = start + segment_m * np.arange(n_seg + 1)
    edges[-1] = end
    rs = [iri.rectified_slope(p.elevation, dx) for p in pieces]
    records = []
    for a, b in zip(edges[:-1], edges[1:]):
        values, parts, bands, covered, reasons = [], [], [], 0.0, []
        for p, r in zip(pieces, rs):
            pos = p.start_m + dx * np.arange(r.size)
            sel = (pos >= a - 1e-9) & (pos < b - 1e-9)
            x = p.start_m + dx * np.arange(p.elevation.size)
            inside = (x >= a - 1e-9) & (x <= b + 1e-9)
            if np.any(inside):
                covered += min(b, p.end_m(dx)) - max(a, p.start_m)
                parts.append(p.elevation[inside])
                bands.append(p.confined)
                if p.flagged and p.flagged not in reasons:
                    reasons.append(p.flagged)
            values.append(r[sel])
        v = np.concatenate(values)
        length = b - a
        covered = max(0.0, covered)
        if length < (1.0 - SHORT_TOL) * segment_m:
            reasons.insert(0, f"short: {length:.1f} m of {segment_m:g} m")
        if length - covered > 2 * dx + 1e-9:
            reasons.append(
                f"includes a stop or a stretch left out: {length - covered:.1f} m not estimated"
            )
        gd = weighted_gd(parts, dx, bands)
        records.append(
            {
                "start_m": round(float(a), 6),
                "end_m": round(float(b), 6),
                "covered_m": round(float(covered), 6),
                "iri_m_per_km": float(1000.0 * v.mean()) if v.size else None,
                "gd_n0": gd,
                "iso_class": None if gd is None else iso8608.classify(gd),
                "flag": bool(reasons),
                "flag_reason": "; ".join(reasons) if reasons else None,
            }
        )
    return records


def time_at_distance(distance: np.ndarray, time: np.ndarray, x) -> np.ndarray:
    """Time (s) at which the vehicle reached distance ``x`` (m); the first time during a stop."""
    distance = np.asarray(distance, dtype=float)
    keep = np.concatenate([[True], np.diff(distance) > 0])
    return np.interp(x, distance[keep], np.asarray(time, dtype=float)[keep])


def add_drive(records: list[dict], rec: Recording) -> list[LineString]:
    """Add each segment's mean speed and, with positions, its end positions (in place).

    Parameters
    ----------
    records : list of dict
        From :func:`segment_records`; gain ``mean_speed_m_s`` (segment length over the time
        taken, stops included) and, when ``rec`` has positions, ``start_lat``,
        ``start_lon``, ``end_lat``, ``end_lon`` (degrees).
    rec : Recording

    Returns
    -------
    list of LineString
        The segments' paths as ``[[lon, lat], ...]`` in order along each segment (the end
        points and the fixes between them); empty without positions.
    """
    lines = []
    for r in records:
        ta, tb = time_at_distance(rec.distance, rec.time, [r["start_m"], r["end_m"]])
        r["mean_speed_m_s"] = float((r["end_m"] - r["start_m"]) / max(tb - ta, 1e-12))
        if rec.fixes is None:
            continue
        (la, lb), (oa, ob) = rec.fixes.at([ta, tb])
        r.update(start_lat=float(la), start_lon=float(oa), end_lat=float(lb), end_lon=float(ob))
        inner = (rec.fixes.time > ta) & (rec.fixes.time < tb)
        coords = [[float(oa), float(la)]]
        coords += [[float(o), float(a)] for o, a in zip(rec.fixes.lon[inner], rec.fixes.lat[inner])]
        coords.append([float(ob), float(lb)])
        lines.append(coords)
    return lines


def geojson(records: list[dict], lines: list[LineString]) -> dict:
    """A GeoJSON FeatureCollection (RFC 7946): one LineString Feature per segment record.

    Parameters
    ----------
    records : list of dict
        The segment records (the features' properties).
    lines : list of LineString
        Each segment's ``[[lon, lat], ...]``, as :func:`add_drive` returns.

    Returns
    -------
    dict
        Ready for :func:`json.dump`.
    """
    if len(records) != len(lines):
        raise ValueError(
            f"records and lines must match: {len(records)} records, {len(lines)} lines "
            "(GeoJSON needs positions)"
        )
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": line},
                "properties": record,
            }
            for record, line in zip(records, lines)
        ],
    }


__all__ = [
    "Fixes",
    "Piece",
    "Recording",
    "Stretch",
    "StretchEstimate",
    "TimeGrid",
    "add_drive",
    "band_speed",
    "column_speed",
    "column_values",
    "condition",
    "distance_from_speed",
    "estimate_drive",
    "find_stretches",
    "geojson",
    "grid_range",
    "moving_average",
    "numeric_column",
    "position_fixes",
    "remove_offset",
    "resample",
    "segment_length",
    "segment_records",
    "speed_from_positions",
    "summarise",
    "time_at_distance",
    "time_grid",
    "to_distance_grid",
    "wgs84_distance",
]
