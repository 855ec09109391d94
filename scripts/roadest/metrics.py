"""Error metrics between a true and an estimated road, per sample.

docs/modules.md (roadest.metrics) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import numpy as np

from . import _checks, iso8608
from .truth import central_window, iso_classes
from .units import BAND

DEFAULT_BAND = BAND
"""Default comparison band, cycles/m (wavelengths 1 to 20 m): :data:`roadest.units.BAND`."""
DEFAULT_MARGIN_M = 20.0
"""Default margin dropped at each end of the run, m."""
NAMES = ("relative_error", "rms_error", "gd_error", "correlation")


def check_pair(true, est) -> tuple[np.ndarray, np.ndarray]:
    """A true and an estimated road as float arrays of one shape, both finite; ``ValueError``
    otherwise."""
    true = _checks.finite_signal("true", true)
    est = np.asarray(est, dtype=float)
    if est.shape != true.shape:
        raise ValueError(f"est must have the shape of true {true.shape}, got {est.shape}")
    if not np.all(np.isfinite(est)):
        raise ValueError("est contains NaN or infinite values")
    return true, est


def bandpass(
    signal: np.ndarray, dt: float, speed: float, band: tuple[float, float] = DEFAULT_BAND
) -> np.ndarray:
    """Zero-phase Butterworth band-pass of a road on the time grid to a spatial band.

    Parameters
    ----------
    signal : ndarray
        Elevation, m, shape ``(n,)`` or ``(samples, n)``.
    dt : float
        Time step, s.
    speed : float
        Speed, m/s.
    band : (float, float)
        Spatial band, cycles/m; the temporal band is ``band * speed`` Hz and must lie below
        the Nyquist frequency ``1 / (2 dt)``.

    Returns
    -------
    ndarray
        The band-limited signal, m.
    """
    dt = _checks.positive("dt", dt)
    speed = _checks.positive("speed", speed)
    lo, hi = _checks.band("band", band, lower=0.0)
    f_nyq = 0.5 / dt
    if lo <= 0 or hi * speed >= f_nyq:
        raise ValueError(
            f"band must be inside (0, {f_nyq / speed:.3g}) cycles/m at {speed} m/s and dt = {dt} s, got {band}"
        )
    from scipy import (
        signal as sps,  # deferred: scipy.signal costs ~1 s of start-up per workflow job
    )

    sos = sps.butter(4, [lo * speed, hi * speed], btype="bandpass", fs=1.0 / dt, output="sos")
    x = np.asarray(signal, dtype=float)
    x = x - x.mean(axis=-1, keepdims=True)
    # Odd extension over one period of the low band edge (scipy's default pads only a few
    # samples, and the end transients then ring into the central window).
    padlen = min(x.shape[-1] - 1, int(round(1.0 / (lo * speed * dt))))
    return sps.sosfiltfilt(sos, x, axis=-1, padlen=padlen)


def relative_error(
    true, est, dt: float, speed: float, band=DEFAULT_BAND, margin_m: float = DEFAULT_MARGIN_M
):
    """Band-limited relative L2 error, percent: ``100 ||W B (est - true)|| / ||W B true||``.

    Parameters
    ----------
    true, est : ndarray
        True and estimated road on the time grid, m, shape ``(n,)`` or ``(samples, n)``.
    dt : float
        Time step, s.
    speed : float
        Speed, m/s.
    band : (float, float)
        Spatial band, cycles/m.
    margin_m : float
        Distance dropped at each end, m.

    Returns
    -------
    ndarray
        Percent, one value per sample (0-D for 1-D input).
    """
    true, est = check_pair(true, est)
    w = central_window(true.shape[-1], dt, speed, margin_m)
    return band_relative_error(
        bandpass(true, dt, speed, band)[..., w], bandpass(est, dt, speed, band)[..., w]
    )


def band_relative_error(bt: np.ndarray, be: np.ndarray) -> np.ndarray:
    """``100 ||be - bt|| / ||bt||`` along the last axis, percent: :func:`relative_error` of
    roads already band-passed and cut to the central window."""
    return 100.0 * np.linalg.norm(be - bt, axis=-1) / np.linalg.norm(bt, axis=-1)


def band_correlation(bt: np.ndarray, be: np.ndarray) -> np.ndarray:
    """Pearson correlation along the last axis: :func:`correlation` of roads already
    band-passed and cut to the central window."""
    bt = bt - bt.mean(axis=-1, keepdims=True)
    be = be - be.mean(axis=-1, keepdims=True)
    return np.sum(bt * be, axis=-1) / np.sqrt(np.sum(bt**2, axis=-1) * np.sum(be**2, axis=-1))


def rms_error(true, est, dt: float, speed: float, margin_m: float = DEFAULT_MARGIN_M):
    """Relative RMS error over the full band, percent (means removed); see module docstring."""
    true, est = check_pair(true, est)
    w = central_window(true.shape[-1], dt, speed, margin_m)
    t = true[..., w] - true[..., w].mean(axis=-1, keepdims=True)
    e = est[..., w] - true[..., w]
    e = e - e.mean(axis=-1, keepdims=True)
    return 100.0 * np.sqrt(np.mean(e**2, axis=-1) / np.mean(t**2, axis=-1))


def gd_error(
    true, est, dt: float, speed: float, band=DEFAULT_BAND, margin_m: float = DEFAULT_MARGIN_M
):
    """Signed relative error of the fitted Gd(n0), percent; see module docstring."""
    true, est = check_pair(true, est)
    w = central_window(true.shape[-1], dt, speed, margin_m)
    dx = speed * dt
    g_true = iso8608.fit_gd_n0(true[..., w], dx, band)
    g_est = iso8608.fit_gd_n0(est[..., w], dx, band)
    return 100.0 * (g_est - g_true) / g_true


def correlation(
    true, est, dt: float, speed: float, band=DEFAULT_BAND, margin_m: float = DEFAULT_MARGIN_M
):
    """Pearson correlation of the band-limited roads on the central window, in [-1, 1]."""
    true, est = check_pair(true, est)
    w = central_window(true.shape[-1], dt, speed, margin_m)
    return band_correlation(
        bandpass(true, dt, speed, band)[..., w], bandpass(est, dt, speed, band)[..., w]
    )


def all_metrics(
    true, est, dt: float, speed: float, band=DEFAULT_BAND, margin_m: float = DEFAULT_MARGIN_M
) -> dict[str, np.ndarray]:
    """Every metric of :data:`NAMES` for each sample, as a dict of arrays.

    Same definitions as the single functions; each road is band-passed once and shared by
    ``relative_error`` and ``correlation``.
    """
    true, est = check_pair(true, est)
    w = central_window(true.shape[-1], dt, speed, margin_m)
    bt = bandpass(true, dt, speed, band)[..., w]
    be = bandpass(est, dt, speed, band)[..., w]
    return {
        "relative_error": band_relative_error(bt, be),
        "rms_error": rms_error(true, est, dt, speed, margin_m),
        "gd_error": gd_error(true, est, dt, speed, band, margin_m),
        "correlation": band_correlation(bt, be),
    }


# ---- scoring a study's estimates: every metric, IRI and ISO class per sample --------------


def sample_errors(
    true: np.ndarray,
    est: np.ndarray,
    dt: float,
    speed: float,
    band: tuple[float, float],
    margin_m: float,
    truth: dict,
    band_true: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Every metric, IRI and class of one estimator's estimates against the true roads.

    The same values as :func:`all_metrics` plus :func:`roadest.iri.iri` and
    :func:`roadest.iso8608.fit_gd_n0` of both roads on the central window, but the true
    road's fitted Gd(n0), IRI and class come from ``truth`` (:func:`roadest.truth.summary`), and the
    estimate's Gd(n0) is fitted once and shared by ``gd_error`` and ``class_est``.

    Parameters
    ----------
    true, est : ndarray
        True and estimated roads on the time grid, m, shape ``(samples, n)``.
    dt, speed, band, margin_m
        As in :func:`roadest.truth.summary`.
    truth : dict
        :func:`roadest.truth.summary` of ``true`` with the same grid, band and margin.
    band_true : ndarray, optional
        The band-passed true road on the central window (:func:`bandpass` of ``true``,
        then the window), when several estimators are scored against the same roads.

    Returns
    -------
    dict
        ``relative_error``, ``rms_error``, ``gd_error`` (%), ``correlation``, ``iri_est``
        (m/km), ``iri_error`` (%, signed), ``class_est``, ``class_hit``; one value per sample.
    """
    from . import iri

    true, est = check_pair(true, est)
    w = central_window(true.shape[-1], float(dt), float(speed), float(margin_m))
    dx = float(speed) * float(dt)
    bt = bandpass(true, dt, speed, band)[:, w] if band_true is None else band_true
    be = bandpass(est, dt, speed, band)[:, w]
    gd_est = np.asarray(iso8608.fit_gd_n0(est[:, w], dx, tuple(band)), float).reshape(-1)
    iri_est = np.asarray(iri.iri(est[:, w], dx), float).reshape(-1)
    gd_true, iri_true = np.asarray(truth["gd_true"], float), np.asarray(truth["iri_true"], float)
    class_est = iso_classes(gd_est)
    return {
        "relative_error": band_relative_error(bt, be),
        "rms_error": np.asarray(rms_error(true, est, dt, speed, margin_m), float),
        "gd_error": 100.0 * (gd_est - gd_true) / gd_true,
        "correlation": band_correlation(bt, be),
        "iri_est": iri_est,
        "iri_error": 100.0 * (iri_est - iri_true) / iri_true,
        "class_est": class_est,
        "class_hit": np.asarray(truth["class_true"]) == class_est,
    }
