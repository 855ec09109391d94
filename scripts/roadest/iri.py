"""International Roughness Index (IRI) of a road profile, following ASTM E1926.

docs/modules.md (roadest.iri) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.linalg
import scipy.signal

from . import _checks

K1 = 653.0
"""Tyre stiffness over sprung mass, s^-2."""
K2 = 63.3
"""Suspension stiffness over sprung mass, s^-2."""
C = 6.0
"""Suspension damping over sprung mass, s^-1."""
MU = 0.15
"""Unsprung over sprung mass."""
SPEED = 80.0 / 3.6
"""Simulated speed, m/s (80 km/h)."""
BASE_M = 0.25
"""Moving-average (slope) base length, m."""
INIT_M = 11.0
"""Length over which the initial slope is averaged, m."""
MAX_DX = 0.3
"""Largest accepted sample interval, m (the 250 mm smoothing needs intervals below ~0.3 m)."""


def golden_car() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous state-space matrices of the golden car with the profile slope as input.

    Returns
    -------
    A : ndarray, shape (4, 4)
        System matrix, state ``[z_s, z_s', z_u, z_u']`` (slope units; rates in 1/s).
    B : ndarray, shape (4,)
        Input vector for the profile slope (m/m).
    c : ndarray, shape (4,)
        Output row: ``z_s - z_u``, the rectified quantity of the IRI (m/m).
    """
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-K2, -C, K2, C],
            [0.0, 0.0, 0.0, 1.0],
            [K2 / MU, C / MU, -(K1 + K2) / MU, -C / MU],
        ]
    )
    B = np.array([0.0, 0.0, 0.0, K1 / MU])
    c = np.array([1.0, 0.0, -1.0, 0.0])
    return A, B, c


def transition(dx: float) -> tuple[np.ndarray, np.ndarray]:
    """State-transition matrix and input vector of the golden car over one interval.

    Parameters
    ----------
    dx : float
        Profile sample interval, m (the time step is ``dx / V``, V = 80 km/h).

    Returns
    -------
    ST : ndarray, shape (4, 4)
        ``expm(A dt)``.
    PR : ndarray, shape (4,)
        ``A^-1 (ST - I) B``: the response to a slope held constant over the interval.
    """
    dx = _checks.positive("dx", dx, upper=MAX_DX)
    A, B, _ = golden_car()
    ST = scipy.linalg.expm(A * (dx / SPEED))
    PR = np.linalg.solve(A, (ST - np.eye(4)) @ B)
    return ST, PR


def base_intervals(dx: float) -> int:
    """Number of sample intervals in the 250 mm slope base: ``max(1, round(0.25 / dx))``."""
    dx = _checks.positive("dx", dx, upper=MAX_DX)
    return max(1, int(round(BASE_M / dx)))


@functools.lru_cache(maxsize=64)
def _modal_sections(dx: float) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """The recursion from slope input to ``z1 - z3`` as parallel real second-order filters.

    ``ST = V diag(lambda) V^-1``; each complex-conjugate pair of modes (the golden car has two:
    body and wheel hop) contributes ``2 Re(g / (1 - lambda q^-1))``, a real biquad. Cached
    per ``dx`` (read-only arrays): a calibration from section IRIs asks for the same interval
    hundreds of times, and the matrix exponential is most of a short section's cost.
    """
    ST, PR = transition(dx)
    _, _, c = golden_car()
    lam, V = np.linalg.eig(ST)
    g = (c @ V) * np.linalg.solve(V, PR)  # output weight times input weight of each mode
    upper = np.flatnonzero(lam.imag > 0)
    if len(upper) != 2 or np.sum(lam.imag < 0) != 2:
        raise RuntimeError(f"golden car modes are not two conjugate pairs: {lam}")
    sections = []
    for j in upper:
        b = np.array([2.0 * g[j].real, -2.0 * (g[j] * np.conj(lam[j])).real])
        a = np.array([1.0, -2.0 * lam[j].real, abs(lam[j]) ** 2])
        b.flags.writeable = a.flags.writeable = False
        sections.append((b, a))
    return tuple(sections)


def rectified_slope(profile, dx: float) -> np.ndarray:
    """Rectified slope ``|z_s - z_u|`` of the golden car at each interval, m/m.

    Parameters
    ----------
    profile : array_like
        Elevation, m, at ``x = i * dx``, shape ``(n,)`` or ``(samples, n)``; at least 11 m
        plus one slope base long.
    dx : float
        Sample interval, m, ``0 < dx <= 0.3``.

    Returns
    -------
    ndarray
        Shape ``(n - k,)`` or ``(samples, n - k)`` with ``k`` = :func:`base_intervals`;
        element ``i`` belongs to the interval starting at ``x = i * dx``. Its mean times
        1000 is the IRI in m/km.
    """
    dx = _checks.positive("dx", dx, upper=MAX_DX)
    y = _checks.finite_signal("profile", profile, min_length=2)
    k = base_intervals(dx)
    n_init = int(round(INIT_M / dx))
    if y.shape[-1] - 1 < max(n_init, k + 1):
        raise ValueError(
            f"profile must span at least {INIT_M} m (the IRI initialisation length) at dx = {dx} m, "
            f"i.e. {max(n_init, k + 1) + 1} points; got {y.shape[-1]} points ({(y.shape[-1] - 1) * dx:.2f} m)"
        )
    slope = (y[..., k:] - y[..., :-k]) / (k * dx)
    s0 = (y[..., n_init] - y[..., 0]) / (n_init * dx)
    u = slope - s0[..., None]
    out = np.zeros(u.shape)
    for b, a in _modal_sections(dx):
        out += scipy.signal.lfilter(b, a, u, axis=-1)
    return np.abs(out)


def iri(profile, dx: float):
    """International Roughness Index of a profile (ASTM E1926), m/km.

    Parameters
    ----------
    profile : array_like
        Elevation, m, at ``x = i * dx``, shape ``(n,)`` or ``(samples, n)``; at least 11 m
        long (the initialisation length).
    dx : float
        Sample interval, m, ``0 < dx <= 0.3``. The 250 mm moving average spans
        ``max(1, round(0.25 / dx))`` intervals (exactly 250 mm when dx divides it).

    Returns
    -------
    float or ndarray
        IRI, m/km (= mm/m), one value per profile (a scalar for 1-D input).

    Notes
    -----
    A zero or constant-slope profile gives 0; the IRI is proportional to the profile's
    amplitude. Typical values: 1-2 m/km new asphalt, 6-10 m/km a rough paved road.
    """
    return 1000.0 * np.mean(rectified_slope(profile, dx), axis=-1)


def iri_segments(profile, dx: float, segment_m: float = 100.0, *, partial: bool = True):
    """IRI per consecutive segment of the profile, m/km, with one continuous simulation.

    The golden car runs over the whole profile once (initialised on its first 11 m, as in
    :func:`iri`); the rectified slope is then averaged over each segment, as profile software
    reports IRI per reporting interval.

    Parameters
    ----------
    profile : array_like
        Elevation, m, at ``x = i * dx``, shape ``(n,)`` or ``(samples, n)``.
    dx : float
        Sample interval, m, ``0 < dx <= 0.3``.
    segment_m : float
        Segment length, m (> 0, rounded to a whole number of intervals).
    partial : bool
        Keep a shorter last segment (default) instead of dropping it.

    Returns
    -------
    edges : ndarray, shape (n_segments + 1,)
        Segment boundaries, m from the start of the profile.
    values : ndarray, shape (n_segments,) or (samples, n_segments)
        IRI of each segment, m/km.
    """
    segment_m = _checks.positive("segment_m", segment_m)
    rs = rectified_slope(profile, dx)
    m = rs.shape[-1]
    per = max(1, int(round(segment_m / dx)))
    starts = list(range(0, m, per))
    if not partial and m % per:
        starts = starts[:-1]
    if not starts:
        raise ValueError(
            f"segment_m = {segment_m} m is longer than the profile ({m * dx:.2f} m of IRI output) and partial=False"
        )
    ends = [min(s + per, m) for s in starts]
    values = np.stack([1000.0 * rs[..., s:e].mean(axis=-1) for s, e in zip(starts, ends)], axis=-1)
    edges = np.array([s * dx for s in starts] + [ends[-1] * dx])
    return edges, values


# ----------------------------------------------------------------------------- irregular spacing

SUB_STEP_M = 0.02
"""Largest spacing of the points where :func:`irregular_response` evaluates the exact state
(the rectified slope's average is a trapezoid sum over them; the state itself is exact)."""


def _modes_per_metre():
    """Golden car in modal form per metre of travel: eigenvalues, input and output weights."""
    A, B, c = golden_car()
    lam, V = np.linalg.eig(A / SPEED)
    return lam, np.linalg.solve(V, B / SPEED), c @ V


def _phi(z: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``phi1 = (e^z - 1) / lam`` and ``phi2 = (e^z - 1 - z) / (lam^2 h)`` with ``z = lam h``
    (responses over ``h`` to a unit constant and a unit ramp input), series for small z."""
    small = np.abs(z) < 1e-3
    zs = np.where(small, 1.0, z)
    em1 = np.expm1(zs)
    p1 = np.where(small, 1 + z / 2 + z**2 / 6 + z**3 / 24, em1 / zs)
    p2 = np.where(small, 0.5 + z / 6 + z**2 / 24 + z**3 / 120, (em1 - zs) / zs**2)
    return p1 * h, p2 * h


def _linear_recurrence(decay: np.ndarray, drive: np.ndarray, x: np.ndarray, lam: np.ndarray):
    """Solve ``w[j+1] = decay[j] w[j] + drive[j]`` from ``w[0] = 0`` for every mode, exactly,
    in blocks short enough that ``exp(-lam (x - x_block))`` stays well inside float range."""
    span = 30.0 / float(np.max(np.abs(lam.real)))
    w = np.zeros((x.size, lam.size), dtype=complex)
    block = np.floor((x - x[0]) / span).astype(int)
    starts = np.flatnonzero(np.r_[True, np.diff(block) > 0])
    ends = np.r_[starts[1:], x.size - 1]
    for b, e in zip(starts, ends):
        if e <= b:
            continue
        rel = x[b + 1 : e + 1] - x[b]
        grow = np.exp(-np.outer(rel, lam))
        acc = np.cumsum(grow * drive[b:e], axis=0)
        w[b + 1 : e + 1] = np.exp(np.outer(rel, lam)) * (w[b] + acc)
    return w


def _check_irregular(distance, elevation) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(distance, dtype=float)
    y = np.asarray(elevation, dtype=float)
    if x.ndim != 1 or y.shape != x.shape:
        raise ValueError(
            f"distance and elevation must be 1-D of one length, got {x.shape} and {y.shape}"
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("distance and elevation must be finite (no NaN)")
    if x.size < 2 or np.any(np.diff(x) <= 0):
        raise ValueError("distance must hold at least 2 points, strictly increasing")
    if x[-1] - x[0] < INIT_M + BASE_M:
        raise ValueError(
            f"the profile covers {x[-1] - x[0]:.2f} m; the IRI needs at least {INIT_M + BASE_M:g} m"
        )
    return x, y


def irregular_response(distance, elevation, extra=()) -> tuple[np.ndarray, np.ndarray]:
    """Exact golden-car response to a piecewise-linear profile at any spacing.

    The profile is the linear interpolant of the points; the tyre's 250 mm moving average of
    its slope is ``u(x) = (y(x + 0.25) - y(x)) / 0.25``, linear between the breakpoints
    ``x_i`` and ``x_i - 0.25``; the car starts at rest in the steady state of the first
    11 m's slope (as :func:`iri`); over each piece the ODE is solved in closed form (modal
    matrix exponential, a linear input on each piece), so the state is exact at every point.
    Points are added so that none is more than :data:`SUB_STEP_M` from the next (where the
    rectified slope is evaluated) and at ``extra`` distances (segment ends).

    Parameters
    ----------
    distance : array_like
        Distance, m, strictly increasing, at least 11.25 m.
    elevation : array_like
        Elevation, m.
    extra : array_like
        Distances to include among the points, m.

    Returns
    -------
    x : ndarray
        Points from ``distance[0]`` to ``distance[-1] - 0.25``, m.
    rs : ndarray
        Rectified slope ``|z_s - z_u|`` there, m/m.
    """
    x, y = _check_irregular(distance, elevation)
    end = x[-1] - BASE_M
    cand = np.concatenate([x, x - BASE_M, np.asarray(extra, dtype=float), [end]])
    bp = np.unique(cand[(cand >= x[0]) & (cand <= end)])
    bp = bp[np.r_[True, np.diff(bp) > 1e-9]]
    parts = np.maximum(1, np.ceil(np.diff(bp) / SUB_STEP_M - 1e-9).astype(int))
    piece = np.repeat(np.arange(parts.size), parts)
    frac = (np.arange(piece.size) - np.repeat(np.cumsum(parts) - parts, parts)) / parts[piece]
    pts = np.r_[bp[piece] + frac * np.diff(bp)[piece], bp[-1]]
    s0 = (np.interp(x[0] + INIT_M, x, y) - y[0]) / INIT_M
    e = (np.interp(pts + BASE_M, x, y) - np.interp(pts, x, y)) / BASE_M - s0
    lam, beta, gamma = _modes_per_metre()
    h = np.diff(pts)
    z = np.outer(h, lam)
    p1, p2 = _phi(z, h[:, None])
    drive = beta * (e[:-1, None] * p1 + (e[1:] - e[:-1])[:, None] * p2)
    w = _linear_recurrence(np.exp(z), drive, pts, lam)
    return pts, np.abs((w @ gamma).real)


def iri_irregular(distance, elevation) -> float:
    """IRI of a profile sampled at any spacing, m/km: the exact piecewise-linear method.

    Sroubek, Sorel and Zak (2021) solve the golden car exactly for a profile that is linear
    between its samples, so irregular spacing needs no resampling; here the 250 mm moving
    average is taken exactly on that piecewise-linear profile (:func:`irregular_response`).
    The IRI is ``1000 / L`` times the integral of the rectified slope over the output range
    ``[x0, x_end - 0.25]``. It is the limit of :func:`iri` on ever finer uniform grids of
    the same piecewise-linear profile; on a uniform grid whose step divides 0.25 m, :func:`iri`
    differs from it by its holding of the smoothed slope over each step (measured on a
    random profile: 1.3e-3 to 1.4e-3 relative at 0.05 m, 1.4e-4 to 1.7e-4 at 0.01 m, 2 % at
    0.25 m, where the slope of each 0.25 m piece is held; see tests/test_iri.py), which is
    why uniform profiles keep :func:`iri` (:func:`roadest.profile_files.segment_iri`).

    Parameters
    ----------
    distance, elevation : array_like
        Points of the profile, m (distance strictly increasing, at least 11.25 m).

    Returns
    -------
    float
        IRI, m/km.

    References
    ----------
    F. Sroubek, M. Sorel, J. Zak (2021), Precise International Roughness Index calculation,
    International Journal of Pavement Research and Technology 15, 1413-1419.
    """
    x, rs = irregular_response(distance, elevation)
    return 1000.0 * float(np.trapezoid(rs, x) / (x[-1] - x[0]))


def iri_segments_irregular(distance, elevation, segment_m: float = 100.0, *, partial: bool = True):
    """IRI per consecutive segment of a profile at any spacing, m/km (one continuous run).

    As :func:`iri_segments` (segments laid from the first point, the last one ending where
    the output ends, ``x_end - 0.25``), with :func:`irregular_response`; segment ends are
    points of the integration, so each segment's integral is exact to the trapezoid sum.

    Returns
    -------
    edges : ndarray
        Segment boundaries, m from the first point.
    values : ndarray
        IRI of each segment, m/km.
    """
    segment_m = _checks.positive("segment_m", segment_m)
    x0 = float(np.asarray(distance, dtype=float)[0])
    end = float(np.asarray(distance, dtype=float)[-1]) - BASE_M
    inner = x0 + segment_m * np.arange(1, int(np.floor((end - x0) / segment_m + 1e-9)) + 1)
    x, rs = irregular_response(distance, elevation, extra=inner)
    edges = np.unique(np.concatenate([[x0], inner[inner < end - 1e-9], [end]]))
    if not partial and (edges[-1] - edges[-2]) < segment_m * (1 - 1e-9):
        edges = edges[:-1]
    if edges.size < 2:
        raise ValueError(f"segment_m = {segment_m} m is longer than the profile and partial=False")
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rs[1:] + rs[:-1]) * np.diff(x))])
    at = np.interp(edges, x, cum)
    return edges - x0, 1000.0 * np.diff(at) / np.diff(edges)


__all__ = [
    "iri",
    "iri_segments",
    "iri_irregular",
    "iri_segments_irregular",
    "irregular_response",
    "rectified_slope",
    "golden_car",
    "transition",
    "base_intervals",
]
