"""The vertical of a phone's three axes: gravity's direction, followed if the phone tilts."""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.ndimage

from ._table import RecordingError

TILT_WINDOW_S = 10.0
"""Running-mean window of the gravity direction, s (long enough to average out most braking
and cornering, short enough to follow a phone that slides in its holder)."""
QUIET = 0.01
"""Samples whose running-mean acceleration is within this fraction of its median length are
"quiet" (horizontal acceleration below ~14 % of g); the local vertical is read from them
only and interpolated in time between them."""
DRIFT_DEG = 25.0
"""The vertical is followed when the local vertical strays more than this from the mean one.
Road grade, banking, body roll and sustained cornering move gravity's direction in a phone
held fixed in the car by up to 15 degrees (the five phyphox drives of tests/data, 10 s
window, quiet samples), and there the car's own axis (the mean direction) is the vertical
wanted; a phone that slid or was moved in its holder turns by more."""
MIN_GRAVITY = 5.0
"""A mean acceleration below this (m/s^2) has no gravity in it, so no vertical."""
AXES = {"x": 0, "y": 1, "z": 2}


@dataclasses.dataclass(frozen=True)
class Vertical:
    """How ``a1`` was taken from three axes.

    Attributes
    ----------
    method : str
        ``"gravity, fixed"`` (the mean gravity direction), ``"gravity, followed"`` (its
        running mean over ``window_s``), ``"gravity sensor"`` or ``"stated axis <axis>"``.
    gravity : tuple of float
        Mean gravity vector in the phone's axes (x, y, z), m/s^2 (the mean acceleration with
        gravity, or the mean of the gravity sensor).
    magnitude : float
        Its length, m/s^2.
    tilt_deg : float
        Angle between the mean vertical and the phone's z axis (0: lying flat), degrees.
    drift_deg : float
        Largest angle between the running-mean vertical and the mean vertical, degrees.
    followed : bool
        The running-mean vertical was used (``drift_deg`` > :data:`DRIFT_DEG`).
    window_s : float
        Running-mean window, s.
    """

    method: str
    gravity: tuple
    magnitude: float
    tilt_deg: float
    drift_deg: float
    followed: bool
    window_s: float


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _angle_deg(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.sum(u * w, axis=-1), -1.0, 1.0)))


def local_vertical(ref: np.ndarray, dt: float, window_s: float = TILT_WINDOW_S) -> np.ndarray:
    """Unit vertical at each sample: the running mean of the acceleration vector over
    ``window_s`` (:func:`scipy.ndimage.uniform_filter1d`, edges held), kept at the quiet
    samples (:data:`QUIET`) and interpolated linearly between them (held at the ends).

    Parameters
    ----------
    ref : ndarray, shape (n, 3)
        Acceleration with gravity (or a gravity sensor's vector), m/s^2.
    dt : float
        Sample step, s.
    window_s : float
        Window, s.

    Returns
    -------
    ndarray, shape (n, 3)
    """
    size = max(1, int(round(window_s / dt)))
    mean = scipy.ndimage.uniform_filter1d(ref, size=size, axis=0, mode="nearest")
    length = np.linalg.norm(mean, axis=1)
    quiet = np.flatnonzero(np.abs(length - np.median(length)) <= QUIET * np.median(length))
    if quiet.size < 2:
        return _unit(mean)
    i = np.arange(ref.shape[0])
    return _unit(np.stack([np.interp(i, quiet, mean[quiet, k]) for k in range(3)], axis=1))


def gravity_vertical(
    xyz,
    dt: float,
    *,
    window_s: float = TILT_WINDOW_S,
    drift_deg: float = DRIFT_DEG,
    gravity=None,
    follow: bool | None = None,
) -> tuple[np.ndarray, Vertical]:
    """Vertical acceleration from three axes, projected on gravity's direction.

    The gravity direction is the mean of the acceleration vector (with gravity), or of a
    gravity sensor's vector when ``gravity`` is given (then ``xyz`` may be free of gravity).
    :func:`local_vertical` gives the direction over time; if that strays more than
    ``drift_deg`` from the mean (or ``follow`` is True), each sample is projected on its
    local unit vector, else on the mean one. Both sign
    conventions (Android's applied force, iOS's inertial force) give upward motion as
    positive, as gravity's reported direction flips with them.

    Parameters
    ----------
    xyz : array_like, shape (n, 3)
        Accelerations along the phone's x, y, z, m/s^2.
    dt : float
        Median sample step, s.
    window_s : float
        Running-mean window, s (> 0).
    drift_deg : float
        Threshold for following the vertical, degrees.
    gravity : array_like, shape (n, 3), optional
        Gravity sensor's vector at the same times, m/s^2.
    follow : bool, optional
        Follow the local vertical (True), keep the mean one (False); default: decided by
        ``drift_deg``.

    Returns
    -------
    a1 : ndarray
        ``xyz`` projected on the vertical (gravity included when ``xyz`` holds it), m/s^2.
    Vertical
    """
    xyz = np.asarray(xyz, dtype=float)
    ref = xyz if gravity is None else np.asarray(gravity, dtype=float)
    mean = ref.mean(axis=0)
    mag = float(np.linalg.norm(mean))
    if mag < MIN_GRAVITY:
        raise RecordingError(
            f"the mean acceleration is {mag:.3g} m/s^2, so gravity is not in these axes and the "
            "vertical cannot be found: record acceleration with gravity (or a gravity sensor), or "
            "state the phone's upward axis (vertical='z', '-z', 'x', ...)"
        )
    u_mean = mean / mag
    local = local_vertical(ref, dt, window_s)
    drift = float(np.max(_angle_deg(local, u_mean)))
    followed = drift > drift_deg if follow is None else bool(follow)
    u = local if followed else u_mean
    a1 = np.sum(xyz * u, axis=-1)
    method = "gravity sensor" if gravity is not None else "gravity"
    vertical = Vertical(
        method=f"{method}, {'followed' if followed else 'fixed'}",
        gravity=tuple(float(g) for g in mean),
        magnitude=mag,
        tilt_deg=float(np.degrees(np.arccos(min(1.0, abs(u_mean[2]))))),
        drift_deg=drift,
        followed=followed,
        window_s=float(window_s),
    )
    return a1, vertical


def stated_vertical(xyz, axis: str) -> tuple[np.ndarray, Vertical]:
    """Vertical acceleration as one stated phone axis (``"z"``, ``"-z"``, ``"x"``, ...)."""
    key = str(axis).strip().lower()
    sign = -1.0 if key.startswith("-") else 1.0
    key = key.lstrip("+-")
    if key not in AXES:
        raise RecordingError(
            f"vertical must be a phone axis x, y or z, with - for one pointing down; got {axis!r}"
        )
    xyz = np.asarray(xyz, dtype=float)
    a1 = sign * xyz[:, AXES[key]]
    mean = xyz.mean(axis=0)
    vertical = Vertical(
        method=f"stated axis {axis}",
        gravity=tuple(float(g) for g in mean),
        magnitude=float(np.linalg.norm(mean)),
        tilt_deg=float("nan"),
        drift_deg=float("nan"),
        followed=False,
        window_s=float("nan"),
    )
    return a1, vertical
