"""The model of the ``adaptive`` estimator (private): transfer functions and the road prior.

docs/modules.md (roadest.estimators._adaptive_model) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from .. import iso8608

PRIOR_KINDS = ("iso", "slope", "convex")
"""Nested road-prior families, from ISO 8608's w = 2 to a free slope and a convex curvature."""
WAVINESS_RANGE = (1.0, 4.5)
"""Search range of the fitted waviness w (ISO 8608's roads lie within 1.5 to 3.5)."""
CURVATURE_RANGE = (0.0, 1.0)
"""Search range of the log-log curvature c of the ``convex`` prior."""


def rfft(x: np.ndarray, n: int | None = None) -> np.ndarray:
    """Real FFT along the last axis in single precision, returned as complex128.

    The estimator's arithmetic is in double precision; the transforms, the largest part of
    its cost on long runs, are done in single (relative error about 1e-7, far below the
    estimates' own scatter) at half the cost.
    """
    return scipy.fft.rfft(np.asarray(x, dtype=np.float32), n=n, axis=-1).astype(np.complex128)


def irfft(X: np.ndarray, n: int) -> np.ndarray:
    """Inverse of :func:`rfft` (single-precision transform), float64."""
    return scipy.fft.irfft(np.asarray(X, dtype=np.complex64), n, axis=-1).astype(np.float64)


def s_grid(f: np.ndarray, dt: float, warp: bool) -> np.ndarray:
    """Laplace variable ``2 pi j f`` on an FFT grid, optionally bilinear-warped.

    Parameters
    ----------
    f : ndarray
        Frequencies, Hz, in ``[0, 1 / (2 dt)]``.
    dt : float
        Time step, s.
    warp : bool
        Evaluate at ``tan(pi f dt) / (pi dt)``: the exact discrete response of a recording
        made by a constant-step Newmark (average acceleration) integrator at ``dt``. A real
        recorder samples a continuous response: no warp.

    Returns
    -------
    ndarray
        Complex, ``f.shape``, 1/s.
    """
    f = np.asarray(f, dtype=float)
    if warp:
        f = np.tan(np.pi * np.minimum(f * dt, 0.5 - 1e-9)) / (np.pi * dt)
    return 2j * np.pi * f


def _col(v) -> np.ndarray | float:
    return np.asarray(v, dtype=float)[:, None] if np.ndim(v) else float(v)


def transfer(
    m1: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    m2,
    k2,
    c2,
    s: np.ndarray,
    sensors=("a1", "a2", "deflection"),
    force: bool = False,
) -> tuple[dict, dict | None]:
    """Road-to-sensor and internal-force-to-sensor transfer functions.

    Parameters
    ----------
    m1, p, q : ndarray
        ``(samples,)``: sprung mass (kg), ``k1 / m1`` (1/s^2), ``c1 / m1`` (1/s).
    m2, k2, c2 : float or ndarray
        Unsprung mass (kg), tyre stiffness (N/m), tyre damping (N s/m); scalars or
        ``(samples,)``.
    s : ndarray
        Laplace variable on the grid, ``(nf,)`` (:func:`s_grid`).
    sensors : sequence of str
        Which of ``"a1"``, ``"a2"``, ``"deflection"`` to return.
    force : bool
        Also return the responses to an internal force per unit sprung mass, ``F / m1``
        (m/s^2).

    Returns
    -------
    road : dict
        Sensor unit per metre of road, ``(samples, nf)`` each.
    force : dict or None
        Sensor unit per m/s^2 of ``F / m1``.
    """
    m1, p, q = _col(m1), _col(p), _col(q)
    m2, k2, c2 = _col(m2), _col(k2), _col(c2)
    s2 = s * s
    zs = m1 * (p + q * s)  # suspension impedance k1 + c1 s
    kt = k2 + c2 * s  # tyre impedance
    m11 = m1 * s2 + zs
    m22 = m2 * s2 + zs + kt
    inv = 1.0 / (m11 * m22 - zs * zs)
    out = {}
    x1, x2 = zs * kt * inv, m11 * kt * inv
    for name in sensors:
        out[name] = s2 * x1 if name == "a1" else s2 * x2 if name == "a2" else x1 - x2
    if not force:
        return out, None
    g1, g2 = -m1 * (m2 * s2 + kt) * inv, m1 * m1 * s2 * inv
    gout = {}
    for name in sensors:
        gout[name] = s2 * g1 if name == "a1" else s2 * g2 if name == "a2" else g1 - g2
    return out, gout


def transfer_and_derivatives(
    theta: np.ndarray, m2, k2, c2, s: np.ndarray, sensors=("a1", "a2", "deflection")
) -> tuple[dict, list[dict]]:
    """Road-to-sensor responses and their derivatives with respect to ``theta``.

    Parameters
    ----------
    theta : ndarray
        ``(samples, 3)``: ``log m1``, ``log p``, ``log q`` (p = k1/m1, q = c1/m1).
    m2, k2, c2, s, sensors
        As in :func:`transfer`.

    Returns
    -------
    h : dict
        As ``transfer(...)[0]``.
    dh : list of dict
        ``dh[i][sensor] = d h[sensor] / d theta_i`` (exact: the quotient rule on
        ``x1 = zs kt / det``, ``x2 = m11 kt / det``).
    """
    m1, p, q = (np.exp(theta[:, i])[:, None] for i in range(3))
    m2, k2, c2 = _col(m2), _col(k2), _col(c2)
    s2 = s * s
    zs = m1 * (p + q * s)
    kt = k2 + c2 * s
    m11 = m1 * s2 + zs
    m22 = m2 * s2 + zs + kt
    det = m11 * m22 - zs * zs
    inv = 1.0 / det
    x1, x2 = zs * kt * inv, m11 * kt * inv

    def pack(a, b):
        return {n: s2 * a if n == "a1" else s2 * b if n == "a2" else a - b for n in sensors}

    dzs = [zs, m1 * p, m1 * q * s]  # d zs / d(log m1, log p, log q)
    dm11 = [m1 * s2 + zs, dzs[1], dzs[2]]
    out = []
    for i in range(3):
        ddet = dm11[i] * m22 + m11 * dzs[i] - 2.0 * zs * dzs[i]  # d m22 = d zs
        r = ddet * inv
        out.append(pack((dzs[i] * kt - x1 * ddet) * inv, (dm11[i] * kt) * inv - x2 * r))
    return pack(x1, x2), out


def log_n(f: np.ndarray, speed: float) -> np.ndarray:
    """``L = ln(n / n0)`` with ``n = f / V`` (f > 0), the prior's abscissa."""
    return np.log(np.asarray(f, dtype=float) / (iso8608.N0 * speed))


def design(L: np.ndarray, kind: str, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Design matrix ``X`` and offset of ``log S_r = beta @ X.T + offset`` for a prior kind.

    ``beta = [log Gd(n0)]`` (``"iso"``, offset ``-2 L - ln V``), ``[log Gd(n0), w]``
    (``"slope"``, columns ``1, -L``) or ``[log Gd(n0), w, c]`` (``"convex"``, columns
    ``1, -L, L^2``); the offset carries ``-ln V`` (PSD in time is ``Gd(n) / V``).

    Returns
    -------
    X : ndarray
        ``(nf, k)``.
    offset : ndarray
        ``(nf,)``.
    """
    if kind not in PRIOR_KINDS:
        raise ValueError(f"prior kind must be one of {PRIOR_KINDS}, got {kind!r}")
    L = np.asarray(L, dtype=float)
    one = np.ones_like(L)
    if kind == "iso":
        return one[:, None], -2.0 * L - np.log(speed)
    cols = [one, -L] if kind == "slope" else [one, -L, L * L]
    return np.stack(cols, axis=-1), np.full_like(L, -np.log(speed))


def clip_prior(beta: np.ndarray) -> np.ndarray:
    """Keep w and c (columns 1 and 2 when present) inside their search ranges."""
    beta = beta.copy()
    if beta.shape[1] > 1:
        beta[:, 1] = np.clip(beta[:, 1], *WAVINESS_RANGE)
    if beta.shape[1] > 2:
        beta[:, 2] = np.clip(beta[:, 2], *CURVATURE_RANGE)
    return beta


def prior_psd(beta: np.ndarray, f: np.ndarray, speed: float, kind: str) -> np.ndarray:
    """Road PSD in time ``S_r(f)`` (m^2/Hz) of prior parameters ``beta``, 0 at f = 0."""
    f = np.asarray(f, dtype=float)
    pos = f > 0
    X, off = design(log_n(np.where(pos, f, 1.0), speed), kind, speed)
    out = np.exp(np.clip(beta @ X.T + off, -700.0, 300.0))
    return np.where(pos, out, 0.0)


def extend_prior(beta: np.ndarray, kind: str) -> np.ndarray:
    """``beta`` of a smaller prior family written in the columns of ``kind``."""
    k = {"iso": 1, "slope": 2, "convex": 3}[kind]
    out = np.zeros((beta.shape[0], k))
    out[:, : beta.shape[1]] = beta
    if beta.shape[1] == 1 and k > 1:
        out[:, 1] = 2.0
    return out
