"""Conditioning a recording: uniform time, offset-free sensors, speed and positions.

See docs/recordings.md for the design (rates, resampling, gaps, speed from positions).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _checks
from .geo import wgs84_distance
from .units import KMH, SENSORS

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
SPEED_COLUMNS = {"speed": 1.0, "speed_kmh": KMH}
MAX_SPEED_M_S = 70.0
"""The fastest a survey vehicle drives, m/s (252 km/h): a step between position fixes that is
faster is a position jump, bridged (:func:`bridge_jumps`)."""
BRIDGE_WINDOW_S = 5.0
"""A position jump is bridged at the mean speed over this long before and after it, s."""
"""Speed columns and the factor that turns them into m/s."""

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
        Path length from the first fix, m (:func:`wgs84_distance` between successive fixes;
        across a position jump, bridged: :func:`bridge_jumps`).
    jumps : tuple of (float, float, float, float)
        Per position jump: the time of the fix before it and the time between the fixes (s),
        their distance apart and the path length bridged in its place (m).
    """

    time: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    distance: np.ndarray
    jumps: tuple[tuple[float, float, float, float], ...] = ()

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
    steps, jumps = bridge_jumps(np.diff(t), wgs84_distance(p[:-1], q[:-1], p[1:], q[1:]))
    jumps = tuple((float(t[i]), *rest) for i, *rest in jumps)
    return Fixes(t, p, q, np.concatenate([[0.0], np.cumsum(steps)]), jumps)


def bridge_jumps(
    dt: np.ndarray, apart: np.ndarray, max_speed: float = MAX_SPEED_M_S
) -> tuple[np.ndarray, tuple[tuple[int, float, float, float], ...]]:
    """Path steps between successive fixes with each position jump bridged.

    A run of steps faster than ``max_speed`` is a jump (the phone lost its lock and found it
    elsewhere, or a fix is off; a logger that puts its fixes on the sensor's clock spreads
    one over many steps): no vehicle covered it, and the path length across it is unknown.
    It is bridged at the mean speed of the steps that are not jumps within
    :data:`BRIDGE_WINDOW_S` before and after it, times its duration.

    Parameters
    ----------
    dt : ndarray
        Time between successive fixes, s (> 0).
    apart : ndarray
        Distance between them, m.
    max_speed : float
        The fastest plausible speed, m/s.

    Returns
    -------
    steps : ndarray
        Path length of each step, m.
    jumps : tuple of (int, float, float, float)
        Per jump: the index of its first step, its duration (s), the distance apart and the
        length bridged (m).
    """
    dt, apart = np.asarray(dt, dtype=float), np.asarray(apart, dtype=float)
    jump = apart / dt > max_speed
    t = np.concatenate([[0.0], np.cumsum(dt)])  # the steps' start times, and the last end
    steps = apart.copy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], jump.astype(np.int8), [0]])))
    out = []
    for i0, i1 in zip(edges[::2], edges[1::2]):  # a run of jump steps, [i0, i1)
        near = ~jump & (
            ((t[1:] <= t[i0]) & (t[1:] > t[i0] - BRIDGE_WINDOW_S))
            | ((t[:-1] >= t[i1]) & (t[:-1] < t[i1] + BRIDGE_WINDOW_S))
        )
        v = apart[near].sum() / dt[near].sum() if near.any() else 0.0
        steps[i0:i1] = v * dt[i0:i1]
        out.append(
            (int(i0), float(t[i1] - t[i0]), float(apart[i0:i1].sum()), float(steps[i0:i1].sum()))
        )
    return steps, tuple(out)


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
