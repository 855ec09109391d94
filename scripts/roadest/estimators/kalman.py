"""``kalman``: Kalman filter and Rauch-Tung-Striebel smoother, the road as an augmented state.

docs/modules.md (roadest.estimators.kalman) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .. import iso8608
from .. import spectral as _spectral
from ..vehicle import QuarterCar, state_space
from . import register


def road_model(
    car: QuarterCar, dt: float, speed: float, n00: float = iso8608.N00
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete augmented model for a road of unit Gd(n0).

    Parameters
    ----------
    car : QuarterCar
        Nominal vehicle, scalar fields.
    dt : float
        Time step, s.
    speed : float
        Speed, m/s.
    n00 : float
        Low cut-off of the road model, cycles/m.

    Returns
    -------
    Phi : ndarray
        State transition over ``dt``, (5, 5).
    Q1 : ndarray
        Process noise covariance for ``Gd(n0) = 1 m^3`` (scale it by Gd), (5, 5), SI.
    C : ndarray
        a1 measurement row, (5,).
    """
    A, B, Cv, _ = state_space(car)
    Aa = np.zeros((5, 5))
    Aa[:4, :4] = A
    Aa[:4, 4] = B[:, 0]
    Aa[4, 4] = -2.0 * np.pi * n00 * speed
    q = 2.0 * np.pi**2 * iso8608.N0**2 * speed
    GQG = np.zeros((5, 5))
    GQG[4, 4] = q
    van_loan = scipy.linalg.expm(np.block([[-Aa, GQG], [np.zeros((5, 5)), Aa.T]]) * dt)
    Phi = van_loan[5:, 5:].T
    Q1 = Phi @ van_loan[:5, 5:]
    C = np.append(Cv[0], 0.0)
    return Phi, 0.5 * (Q1 + Q1.T), C


def solve_dare(
    Phi: np.ndarray,
    Q: np.ndarray,
    C: np.ndarray,
    R: np.ndarray,
    *,
    tol: float = 1e-12,
    max_iter: int = 64,
) -> np.ndarray:
    """A priori steady-state covariance of the filter DARE, for a batch of noise levels.

    Solves ``P = Phi P Phi^T - Phi P C^T (C P C^T + R)^-1 C P Phi^T + Q`` for each ``(Q, R)``
    by the structured doubling algorithm (Chu, Fan, Lin & Wang 2004, Algorithm SDA), which
    converges quadratically and, unlike the QZ method of ``scipy.linalg.solve_discrete_are``,
    stays well conditioned when ``R`` is small against ``C P C^T`` (scipy's solver fails with
    "Reordering of (A, B) failed" on this model below about 30 dB SNR; the tests check this
    solver against scipy's where scipy works).

    Parameters
    ----------
    Phi : ndarray
        State transition, (d, d).
    Q : ndarray
        Process noise covariances, (samples, d, d).
    C : ndarray
        Measurement row, (d,).
    R : ndarray
        Measurement noise variances, (samples,).
    tol : float
        Relative change of ``P`` at which the iteration stops.
    max_iter : int
        Iteration cap (each doubles the horizon; 64 covers any stable ``Phi``).

    Returns
    -------
    ndarray
        ``P``, (samples, d, d).
    """
    d = Phi.shape[0]
    eye = np.eye(d)
    A = np.broadcast_to(Phi.T, Q.shape).copy()
    G = (np.outer(C, C)[None] / R[:, None, None]).copy()
    H = Q.copy()
    for _ in range(max_iter):
        W = eye + G @ H
        WA = np.linalg.solve(W, A)  # W^-1 A
        WG = np.linalg.solve(W, G)  # W^-1 G
        At = np.swapaxes(A, 1, 2)
        H_new = H + At @ H @ WA
        G = G + A @ WG @ At
        A = A @ WA
        H_new = 0.5 * (H_new + np.swapaxes(H_new, 1, 2))
        change = np.max(np.abs(H_new - H)) / np.max(np.abs(H_new))
        H = H_new
        if change < tol:
            break
    return H


def steady_gains(
    Phi: np.ndarray, Q: np.ndarray, C: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman gains ``K`` (samples, d) and RTS gains ``J`` (samples, d, d).

    ``P`` from :func:`solve_dare`; ``K = P C^T / (C P C^T + R)``, ``P_f = P - K C P``,
    ``J = P_f Phi^T P^-1``.
    """
    P = solve_dare(Phi, Q, C, R)
    PC = P @ C
    K = PC / (PC @ C + R)[:, None]
    Pf = P - K[:, :, None] * PC[:, None, :]
    # J P = Pf Phi^T  ->  P J^T = Phi Pf  (P, Pf symmetric)
    J = np.swapaxes(np.linalg.solve(P, Phi[None] @ Pf), 1, 2)
    return K, J


MODAL_BLOCK = 32
"""Time steps per block of :func:`_modal_filter` (fastest of 16 to 96 on the benchmark batch)."""
MAX_BASIS_COND = 1e9
"""Largest ``cond(V) cond(W)`` (eigenvector bases of ``F`` and ``J``) a sample is smoothed with
in modal form; the plain recursion takes the others (the study's cars reach 10^7.6)."""
MAX_MODE_GAIN = 1e6
"""Largest ``|1 / (1 - mu_j lambda_i)|`` (a causal-anticausal pair of slow modes) in modal
form (the study's cars reach 10^4.6)."""


def _powers(lam: np.ndarray, p: int) -> np.ndarray:
    """``lam ** [0, 1, ..., p - 1]`` along a new last axis (a running product)."""
    out = np.empty((*lam.shape, p), dtype=complex)
    out[..., 0] = 1.0
    out[..., 1:] = lam[..., None]
    return np.cumprod(out, axis=-1, out=out)


def _modal_filter(
    y: np.ndarray, lam: np.ndarray, coef: np.ndarray, block: int
) -> tuple[np.ndarray, np.ndarray]:
    """``out_k = Re sum_i coef_i z_ik`` with ``z_ik = lam_i z_i(k-1) + y_k``, ``z_i(-1) = 0``.

    Blocked: inside a block of ``block`` steps the output is the FIR of the block's inputs
    with the kernel ``Re sum_i coef_i lam_i^d`` (one matrix product per sample); the modes'
    states are carried from block to block by ``lam^block``.

    Parameters
    ----------
    y : ndarray
        Inputs, ``(samples, n)``, real.
    lam, coef : ndarray
        Poles (``|lam| <= 1``) and output weights, ``(samples, modes)``, complex.
    block : int
        Steps per block.

    Returns
    -------
    out : ndarray
        ``(samples, n)``.
    last : ndarray
        The modes' last states ``z_i(n-1)``, ``(samples, modes)``.
    """
    ns, n = y.shape
    m = lam.shape[1]
    nb = -(-n // block)
    pad = nb * block - n  # leading zeros: the zero initial state is kept
    Y = np.zeros((ns, nb * block))
    Y[:, pad:] = y
    Y = Y.reshape(ns, nb, block)
    pw = _powers(lam, block + 1)  # lam^0 .. lam^block
    kernel = np.einsum("si,sid->sd", coef, pw[:, :, :block]).real
    lag = np.arange(block)[:, None] - np.arange(block)[None, :]
    toeplitz = np.where(lag >= 0, kernel[:, np.maximum(lag, 0)], 0.0)  # [s, l, q] = h[l - q]
    tail = pw[:, :, block - 1 :: -1]  # lam^(block - 1 - q)
    # One product per sample: the blocks' outputs from their own inputs, and their end states.
    weights = np.concatenate([toeplitz, tail.real, tail.imag], axis=1)
    out = Y @ np.swapaxes(weights, 1, 2)
    ends = out[..., block : block + m] + 1j * out[..., block + m :]
    out = out[..., :block]
    states = np.empty((ns, nb, m), dtype=complex)
    state = np.zeros((ns, m), dtype=complex)
    step = pw[:, :, block]
    for b in range(nb):
        state = step * state + ends[:, b]
        states[:, b] = state
    gain = coef[:, :, None] * pw[:, :, 1:]  # coef lam^(l + 1): a carried state's output
    before = np.concatenate([states[:, :-1].real, states[:, :-1].imag], axis=2)
    out[:, 1:] += before @ np.concatenate([gain.real, -gain.imag], axis=1)
    return out.reshape(ns, -1)[:, pad:], states[:, -1]


def _power_sum(g: np.ndarray, lam: np.ndarray, n: int, block: int) -> np.ndarray:
    """``Re sum_i g_i lam_i^k`` for ``k = 0 .. n - 1``, ``(samples, n)`` (blocked powers)."""
    nb = -(-n // block)
    low = _powers(lam, block + 1)
    high = g[:, :, None] * _powers(low[:, :, block], nb)
    low = low[:, :, :block]
    out = np.swapaxes(high.real, 1, 2) @ low.real - np.swapaxes(high.imag, 1, 2) @ low.imag
    return out.reshape(g.shape[0], -1)[:, :n]


def _smooth_recursive(
    a1: np.ndarray, F: np.ndarray, K: np.ndarray, J: np.ndarray, M: np.ndarray, row: np.ndarray
) -> np.ndarray:
    """The filter and RTS recursions step by step (vectorised over samples); ``row``-projected
    smoothed states ``(samples, n)``."""
    n = a1.shape[-1]
    xf = np.einsum("ks,si->ksi", a1.T, K)  # K y_k; becomes x_{k|k} (zero initial state)
    for k in range(1, n):
        xf[k] += np.einsum("sij,sj->si", F, xf[k - 1])
    xs = np.einsum("sij,ksj->ksi", M, xf)  # M x_{k|k}; becomes x_{k|N}
    xs[-1] = xf[-1]
    for k in range(n - 2, -1, -1):
        xs[k] += np.einsum("sij,sj->si", J, xs[k + 1])
    return (xs @ row).T


def _smooth(
    a1: np.ndarray,
    Phi: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    J: np.ndarray,
    row: np.ndarray,
    *,
    block: int = MODAL_BLOCK,
    max_cond: float = MAX_BASIS_COND,
    max_gain: float = MAX_MODE_GAIN,
) -> np.ndarray:
    """Steady-state filter and RTS pass over a batch: ``row . x_{k|N}``, ``(samples, n)``.

    The filter ``x_{k|k} = F x_{k-1|k-1} + K y_k`` (``F = (I - K C) Phi``, zero initial
    state) and the smoother ``x_{k|N} = J x_{k+1|N} + M x_{k|k}`` (``M = I - J Phi``,
    ``x_{N|N}`` at the end) are solved in the modal bases of ``F`` and ``J``, where
    ``row . x_{k|N}`` is a causal and an anticausal sum of first-order modes of ``y`` and a
    decaying term from the last state (docs/modules.md); both sums by
    :func:`_modal_filter`. A sample whose bases have ``cond(V) cond(W) > max_cond``, or a
    pair of modes ``|1 / (1 - mu_j lambda_i)| > max_gain``, or gains that are not finite,
    takes the plain recursion (:func:`_smooth_recursive`).
    """
    d = Phi.shape[0]
    ns, n = a1.shape
    F = (np.eye(d)[None] - K[:, :, None] * C[None, None, :]) @ Phi
    M = np.eye(d)[None] - J @ Phi
    out = np.empty((ns, n))
    modal = np.isfinite(F).all(axis=(1, 2)) & np.isfinite(J).all(axis=(1, 2))
    if modal.any():
        lam, V = np.linalg.eig(F[modal])
        mu, W = np.linalg.eig(J[modal])
        D = 1.0 / (1.0 - mu[:, :, None] * lam[:, None, :])  # [s, j, i]
        cond = np.linalg.cond(V) * np.linalg.cond(W)
        fine = (cond <= max_cond) & (np.abs(D).max(axis=(1, 2)) <= max_gain)  # False for nan
        modal[modal] = fine
        lam, V, mu, W, D = lam[fine], V[fine], mu[fine], W[fine], D[fine]
    if modal.any():
        y = a1[modal]
        Wi = np.linalg.inv(W)
        b = np.einsum("sij,sj->si", np.linalg.inv(V), K[modal])  # input weights of the modes
        G = Wi @ M[modal] @ V  # the smoother's modal input from the filter's modes
        E = Wi @ J[modal] @ Phi @ V  # x_{N|N} - M x_{N|N} in the same bases
        w = row @ W  # output weights of the smoother's modes
        GD = G * D
        alpha = lam * np.einsum("sj,sji->si", w, GD)
        beta = w * np.einsum("sji,si->sj", GD, b)
        causal, last = _modal_filter(y, lam, alpha * b, block)
        last = b * last  # the filter's modes at the last step
        gamma = w * (
            np.einsum("sji,si->sj", E, last) - mu * np.einsum("sji,si->sj", GD, lam * last)
        )
        smooth = _modal_filter(y[:, ::-1], mu, beta, block)[0]
        smooth += _power_sum(gamma, mu, n, block)
        smooth = smooth[:, ::-1]
        smooth[:, 1:] += causal[:, :-1]
        out[modal] = smooth
    if not modal.all():
        rest = ~modal
        out[rest] = _smooth_recursive(a1[rest], F[rest], K[rest], J[rest], M[rest], row)
    return out


def kalman_road(
    a1: np.ndarray,
    dt: float,
    speed: float,
    car: QuarterCar,
    *,
    n00: float = iso8608.N00,
    max_snr_db: float = 60.0,
    noise_band_hz: tuple[float, float] | str | None = None,
    fit_band: tuple[float, float] = _spectral.FIT_BAND,
    chunk: int = 128,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Kalman + RTS estimate of the road from the sprung-mass acceleration.

    Parameters
    ----------
    a1 : ndarray
        Sprung-mass acceleration, m/s^2, ``(samples, n)``.
    dt : float
        Time step, s.
    speed : float
        Speed, m/s.
    car : QuarterCar
        Nominal vehicle (scalar fields).
    n00 : float
        Low cut-off of the road model, cycles/m (> 0).
    max_snr_db : float
        The estimated noise variance is floored at this SNR below the a1 power, dB.
    noise_band_hz : (float, float) or "none", optional
        Band of the noise-floor estimate, Hz (default 50 % to 95 % of Nyquist); ``"none"``
        for a recording confined to the road's band (:func:`roadest.spectral.noise_floor`).
    fit_band : (float, float)
        Spatial band of the road-level fit, cycles/m.
    chunk : int
        Samples per pass of the smoother (memory ~ 60 chunk n bytes, ~ 100 where samples
        take the step-by-step recursion).

    Returns
    -------
    road : ndarray
        Smoothed road, m, shape of ``a1``.
    info : dict
        ``gd_n0`` (m^3) and ``noise_std`` (m/s^2), ``(samples,)``.
    """
    if not (np.isfinite(n00) and n00 > 0):
        raise ValueError(f"n00 must be finite and > 0 cycles/m, got {n00}")
    if int(chunk) != chunk or chunk < 1:
        raise ValueError(f"chunk must be an integer >= 1, got {chunk}")
    chunk = int(chunk)
    if not np.isfinite(max_snr_db):
        raise ValueError(f"max_snr_db must be a finite number of dB, got {max_snr_db}")
    spec = _spectral.data_model(
        a1, dt, speed, car, "a1", noise_band_hz=noise_band_hz, fit_band=fit_band
    )
    power = np.mean((a1 - a1.mean(axis=-1, keepdims=True)) ** 2, axis=-1)
    R = np.maximum(spec["noise"] / (2.0 * dt), power * 10.0 ** (-max_snr_db / 10.0))
    gd = spec["gd_n0"]
    Phi, Q1, C = road_model(car, dt, speed, n00)
    # Work in states scaled by their stationary standard deviations (conditioning).
    sd = np.sqrt(np.diag(scipy.linalg.solve_discrete_lyapunov(Phi, Q1)))
    Phi = Phi * sd[None, :] / sd[:, None]
    Q1 = Q1 / np.outer(sd, sd)
    C = C * sd
    ns, n = a1.shape
    K, J = steady_gains(Phi, gd[:, None, None] * Q1[None], C, R)
    row = np.zeros(5)
    row[4] = sd[4]  # the road state, unscaled
    road = np.empty_like(a1, dtype=float)
    for lo in range(0, ns, chunk):
        sl = slice(lo, lo + chunk)
        road[sl] = _smooth(a1[sl], Phi, C, K[sl], J[sl], row)
    return road, {"gd_n0": gd, "noise_std": np.sqrt(R)}


@register("kalman", sensors=("a1",))
def kalman(observed, dt, speed, car, truth=None, **options):
    """Registry entry: see the module docstring; options are those of :func:`kalman_road`."""
    return kalman_road(observed["a1"], dt, speed, car, **options)
