"""The true road's side of scoring, computed once per true road: the run's central window
and the road's IRI, Gd(n0) and ISO class (the truth stage; roadest.metrics scores an estimate
against them)."""

from __future__ import annotations

import numpy as np

from . import iso8608


def central_window(n: int, dt: float, speed: float, margin_m: float) -> slice:
    """The samples of a time-grid run of ``n`` steps left after dropping ``margin_m`` metres
    at each end (``round(margin_m / (speed dt))`` steps); ``ValueError`` if fewer than 16
    remain."""
    if not (np.isfinite(margin_m) and margin_m >= 0):
        raise ValueError(f"margin_m must be finite and >= 0 m, got {margin_m}")
    k = int(round(margin_m / (speed * dt)))
    if n - 2 * k < 16:
        raise ValueError(
            f"margin_m = {margin_m} m at each end leaves {n - 2 * k} of {n} samples: a run of"
            f" {(n - 1) * speed * dt:.1f} m is too short (need >= 16 samples between the margins)"
        )
    return slice(k, n - k)


def iso_classes(gd_n0) -> np.ndarray:
    """ISO 8608 class of each fitted Gd(n0), m^3; ``""`` where it is not finite and positive
    (e.g. a flagged, all-zero estimate)."""
    gd = np.asarray(gd_n0, dtype=float)
    out = np.full(gd.shape, "", dtype=object)
    ok = np.isfinite(gd) & (gd > 0)
    if ok.any():
        out[ok] = iso8608.classify(gd[ok])
    return out.astype(str)


def summary(
    true: np.ndarray, dt: float, speed: float, band: tuple[float, float], margin_m: float
) -> dict[str, np.ndarray]:
    """What the errors of every estimator need from the true road, computed once.

    Parameters
    ----------
    true : ndarray
        True road on the time grid, m, shape ``(samples, n)``.
    dt, speed : float
        Time step, s, and speed, m/s (spacing ``dx = speed dt``).
    band : (float, float)
        Metric band, cycles/m.
    margin_m : float
        Distance dropped at each end, m.

    Returns
    -------
    dict
        ``iri_true`` (m/km, :func:`roadest.iri.iri` on the central window), ``gd_true``
        (m^3, :func:`roadest.iso8608.fit_gd_n0` over ``band`` on the central window) and
        ``class_true`` (:func:`iso_classes` of ``gd_true``), one value per sample.
    """
    from . import iri  # deferred: scipy.signal and scipy.linalg cost start-up

    true = np.asarray(true, dtype=float)
    w = central_window(true.shape[-1], float(dt), float(speed), float(margin_m))
    dx = float(speed) * float(dt)
    gd = np.asarray(iso8608.fit_gd_n0(true[:, w], dx, tuple(band)), float).reshape(-1)
    return {
        "iri_true": np.asarray(iri.iri(true[:, w], dx), float).reshape(-1),
        "gd_true": gd,
        "class_true": iso_classes(gd),
    }
