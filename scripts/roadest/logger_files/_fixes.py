"""GPS fixes as phone loggers write them: values missing, poor accuracy, onto the sensor's clock."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..geo import wgs84_distance
from ._table import merge_repeated

MAX_ACCURACY_M = 20.0
"""Fixes whose stated horizontal accuracy is worse (larger) than this are left out, m. The
first fixes of a drive are often hundreds of metres off (the five phyphox drives that
tests/data/phyphox-gyor is cut from state 65 to 2767 m at first); once locked, a phone states 3 to 8 m."""
JUMP_M = 2.0 * MAX_ACCURACY_M
"""Two successive kept fixes whose distance exceeds what their GPS speed covers in the time
between them by more than this are a position jump, m: twice the worst accuracy kept, so
that two fixes each off by the most that is kept do not make one (a phone that loses and
finds its lock writes one: 211 m in 2.5 s at 10 m/s in one of the phyphox drives)."""
MAX_SPEED_GAP_S = 5.0
"""The GPS speed becomes the ``speed`` column only if no two successive fixes with a speed
are further apart than this, nor the first or last one from the recording's ends, s."""


@dataclasses.dataclass(frozen=True)
class FixReport:
    """What happened to a logger's position fixes.

    Attributes
    ----------
    read : int
        Fix rows in the file.
    repeated_times_merged : int
        Rows that repeated the previous fix's time, merged into it (the mean).
    no_value : int
        Fixes left out for a missing or impossible position (NaN, out of range, 0/0).
    poor_accuracy : int
        Fixes left out for a stated horizontal accuracy worse than ``max_accuracy_m``.
    max_accuracy_m : float
        That threshold, m.
    kept : int
        Fixes used.
    with_speed : int
        Kept fixes with a valid speed (>= 0; loggers write -1 for none).
    jumps : tuple of (float, float, float)
        Position jumps between kept fixes (:func:`position_jumps`): the first fix's time (s),
        the distance between the two fixes and what the GPS speed covers between them (m).
        Kept, as no fix says which side of a jump is right; reported.
    """

    read: int
    repeated_times_merged: int
    no_value: int
    poor_accuracy: int
    max_accuracy_m: float
    kept: int
    with_speed: int
    jumps: tuple[tuple[float, float, float], ...] = ()


def clean_fixes(
    t: np.ndarray,
    lat: np.ndarray,
    lon: np.ndarray,
    speed: np.ndarray | None,
    accuracy: np.ndarray | None,
    max_accuracy_m: float = MAX_ACCURACY_M,
) -> tuple[dict, FixReport]:
    """Merge fixes that repeat a time, leave out those with no value or poor accuracy.

    Parameters
    ----------
    t : ndarray
        Fix times, s, non-decreasing.
    lat, lon : ndarray
        Degrees (WGS84).
    speed : ndarray, optional
        GPS speed, m/s; negative means none.
    accuracy : ndarray, optional
        Stated horizontal accuracy, m; negative or NaN means not stated (kept).
    max_accuracy_m : float
        Threshold, m.

    Returns
    -------
    fixes : dict
        ``time``, ``lat``, ``lon``, ``speed`` (NaN where none) of the kept fixes.
    FixReport
    """
    n = t.size
    nan = np.full(n, np.nan)
    spd = nan if speed is None else np.where(np.asarray(speed, float) >= 0, speed, np.nan)
    acc = nan if accuracy is None else np.where(np.asarray(accuracy, float) >= 0, accuracy, np.nan)
    cols = {"lat": np.asarray(lat, float), "lon": np.asarray(lon, float), "speed": spd, "acc": acc}
    bad = ~np.isfinite(cols["lat"]) | ~np.isfinite(cols["lon"])
    bad |= (np.abs(cols["lat"]) > 90) | (np.abs(cols["lon"]) > 180)
    bad |= (cols["lat"] == 0) & (cols["lon"] == 0)
    poor = ~bad & (acc > max_accuracy_m)
    keep = ~bad & ~poor
    tt, merged_cols, merged = merge_repeated(t[keep], {k: v[keep] for k, v in cols.items()})
    fixes = {"time": tt, **{k: merged_cols[k] for k in ("lat", "lon", "speed")}}
    report = FixReport(
        read=int(n),
        repeated_times_merged=merged,
        no_value=int(np.count_nonzero(bad)),
        poor_accuracy=int(np.count_nonzero(poor)),
        max_accuracy_m=float(max_accuracy_m),
        kept=int(tt.size),
        with_speed=int(np.count_nonzero(np.isfinite(fixes["speed"]))),
        jumps=position_jumps(fixes),
    )
    return fixes, report


def position_jumps(fixes: dict, jump_m: float = JUMP_M) -> tuple[tuple[float, float, float], ...]:
    """Where successive fixes lie further apart than their GPS speed carries the car.

    Parameters
    ----------
    fixes : dict
        ``time`` (s), ``lat``, ``lon`` (degrees), ``speed`` (m/s, NaN where none).
    jump_m : float
        How much further than the speed covers (the mean of the two fixes' speeds times the
        time between them) makes a jump, m.

    Returns
    -------
    tuple of (float, float, float)
        Per jump: the first fix's time (s), the distance between the fixes and the distance
        the speed covers (m). Pairs without a speed on both fixes are not judged.
    """
    t, lat, lon, v = (np.asarray(fixes[k], dtype=float) for k in ("time", "lat", "lon", "speed"))
    if t.size < 2:
        return ()
    apart = wgs84_distance(lat[:-1], lon[:-1], lat[1:], lon[1:])
    covered = 0.5 * (v[:-1] + v[1:]) * np.diff(t)
    jump = np.isfinite(covered) & (apart - covered > jump_m)
    return tuple((float(t[i]), float(apart[i]), float(covered[i])) for i in np.flatnonzero(jump))


def speed_usable(fix_time: np.ndarray, speed: np.ndarray, t: np.ndarray) -> str | None:
    """Why the GPS speed cannot be the ``speed`` column (None: it can).

    It can when fixes with a speed cover the recording with no gap longer than
    :data:`MAX_SPEED_GAP_S` (between them, or from the recording's start and end).
    """
    have = fix_time[np.isfinite(speed)]
    if have.size < 2:
        return f"{have.size} fix(es) give a speed"
    edges = np.concatenate([[t[0]], have, [t[-1]]])
    gap = np.diff(edges)
    if np.max(gap) > MAX_SPEED_GAP_S:
        i = int(np.argmax(gap))
        return (
            f"no GPS speed for {gap[i]:.1f} s from t = {edges[i]:.1f} s (more than "
            f"{MAX_SPEED_GAP_S:g} s)"
        )
    return None


def on_time_base(t: np.ndarray, fixes: dict) -> tuple[dict, str]:
    """Positions (and the speed, when usable) at the sensor's times.

    Latitude and longitude are interpolated linearly in time between kept fixes and held
    before the first and after the last; the GPS speed likewise between fixes that have one,
    but only when :func:`speed_usable` says so, else there is no ``speed`` column and roadest
    derives the speed from the positions.

    Returns
    -------
    columns : dict
        ``lat``, ``lon`` and possibly ``speed``, arrays of ``t``'s length.
    speed_source : str
        Where the speed will come from, in words.
    """
    if fixes["time"].size == 0:
        return {}, "none: no usable position fix"
    ft = fixes["time"]
    out = {"lat": np.interp(t, ft, fixes["lat"]), "lon": np.interp(t, ft, fixes["lon"])}
    why = speed_usable(ft, fixes["speed"], t)
    if why is None:
        ok = np.isfinite(fixes["speed"])
        out["speed"] = np.interp(t, ft[ok], fixes["speed"][ok])
        return out, f"GPS speed of {int(ok.sum())} fixes, interpolated between them"
    if ft.size < 2:
        return out, f"none usable ({why}; one position fix only)"
    return out, f"from the positions ({why})"
