"""ISO 8608 random road profiles: classes, generators and spectral fits.

docs/modules.md (roadest.iso8608) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import math

import numpy as np

from . import _checks

N0 = 0.1
"""Reference spatial frequency, cycles/m."""
ISO_BAND = (0.011, 2.83)
"""Spatial frequency band of ISO 8608, cycles/m."""
N00 = 0.011
"""Default low cut-off of the white-noise model, cycles/m."""

CLASSES = "ABCDEFGH"
GD_N0 = {c: 16e-6 * 4.0**i for i, c in enumerate(CLASSES)}
"""Geometric mean of Gd(n0) per class, m^3 (A: 16e-6 ... H: 262144e-6)."""
LIMITS = {
    c: (0.0 if c == "A" else g / 2.0, math.inf if c == "H" else g * 2.0) for c, g in GD_N0.items()
}
"""Lower and upper limit of Gd(n0) per class, m^3 (A starts at 0, H is open above)."""

METHODS = ("spectral", "white_noise")
WAVINESS = 2.0
"""ISO 8608's waviness of the class definitions (the default everywhere)."""
WAVINESS_RANGE = (1.0, 4.0)
"""Accepted waviness ``w`` (inclusive)."""


def _check_class(road_class: str) -> str:
    if not isinstance(road_class, str) or road_class.upper() not in GD_N0:
        raise ValueError(f"road_class must be one of {', '.join(CLASSES)}, got {road_class!r}")
    return road_class.upper()


def check_waviness(waviness: float) -> float:
    """Return ``waviness`` as a float if ``1 <= w <= 4`` (:data:`WAVINESS_RANGE`), else raise."""
    lo, hi = WAVINESS_RANGE
    try:
        w = float(waviness)
    except (TypeError, ValueError):
        raise ValueError(
            f"waviness must be a number in [{lo:g}, {hi:g}] (ISO 8608's w), got {waviness!r}"
        ) from None
    if not (lo <= w <= hi):  # also refuses NaN
        raise ValueError(
            f"waviness must be in [{lo:g}, {hi:g}] (ISO 8608's w; 2 is the standard's), "
            f"got {waviness!r}"
        )
    return w


def psd_level(n, gd_n0: float, waviness: float = WAVINESS) -> np.ndarray:
    """ISO 8608 displacement PSD ``Gd(n) = gd_n0 (n / n0)**-w``.

    Parameters
    ----------
    n : array_like
        Spatial frequency, cycles/m (> 0).
    gd_n0 : float
        Gd(n0), m^3.
    waviness : float
        ISO 8608's ``w``, ``1 <= w <= 4`` (default 2, the standard's classes).

    Returns
    -------
    ndarray
        One-sided displacement PSD, m^3.
    """
    w = check_waviness(waviness)
    return gd_n0 * (np.asarray(n, dtype=float) / N0) ** -w


def band_variance(
    gd_n0: float, band: tuple[float, float] = ISO_BAND, waviness: float = WAVINESS
) -> float:
    """Closed-form profile variance over ``band``: the integral of ``Gd(n)`` from n1 to n2.

    ``Gd(n0) n0^w (n1^(1-w) - n2^(1-w)) / (w - 1)``, which is ``Gd(n0) n0^2 (1/n1 - 1/n2)``
    for ``w = 2`` and tends to ``Gd(n0) n0 ln(n2 / n1)`` at ``w = 1``; computed as
    ``Gd(n0) n0 (n0/n1)^(w-1) (-expm1(-(w-1) ln(n2/n1))) / (w-1)``, which is accurate near
    ``w = 1`` too.

    Parameters
    ----------
    gd_n0 : float
        Gd(n0), m^3.
    band : (float, float)
        ``(n1, n2)``, cycles/m, ``0 < n1 < n2``.
    waviness : float
        ISO 8608's ``w``, ``1 <= w <= 4``.

    Returns
    -------
    float
        Variance, m^2.
    """
    n1, n2 = _checks.band("band", band, lower=0.0)
    if n1 <= 0:
        raise ValueError(f"band must start above 0 cycles/m, got {band!r}")
    a = check_waviness(waviness) - 1.0
    span = math.log(n2 / n1)
    shape = span if a == 0.0 else -math.expm1(-a * span) / a
    return gd_n0 * N0 * (N0 / n1) ** a * shape


def n_points(length: float, dx: float) -> int:
    """Number of samples of a profile of ``length`` m at spacing ``dx`` m: ``round(length/dx) + 1``."""
    length = _checks.positive("length", length)
    dx = _checks.positive("dx", dx)
    if dx > length:
        raise ValueError(f"dx must be <= length ({length} m), got {dx}")
    return int(round(length / dx)) + 1


def profile(
    road_class: str,
    length: float,
    dx: float,
    rng: np.random.Generator,
    method: str = "spectral",
    *,
    n_profiles: int | None = None,
    gd_n0: float | None = None,
    n00: float = N00,
    waviness: float = WAVINESS,
) -> np.ndarray:
    """Random ISO 8608 road profile.

    Parameters
    ----------
    road_class : str
        ISO 8608 class, ``"A"`` to ``"H"``; sets Gd(n0) to the class's geometric mean.
    length : float
        Length of the profile, m.
    dx : float
        Spacing, m. The profile is sampled at ``x = i * dx``, ``i = 0 .. round(length/dx)``.
        For ``"spectral"`` it must resolve the ISO band: ``dx <= 1 / (2 * 2.83)`` m.
    rng : numpy.random.Generator
        Source of randomness.
    method : {"spectral", "white_noise"}
        ``"spectral"``: sum of harmonics with ISO amplitudes ``sqrt(2 Gd(n_k) dn)`` and
        uniform random phases over the ISO band (0.011 to 2.83 cycles/m), by inverse FFT;
        any ``waviness``.
        ``"white_noise"``: the integrated white-noise model of the paper's eq. (2.2) in the
        corrected form ``dr/dx = -2 pi n00 r + 2 pi n0 sqrt(Gd(n0)) w(x)`` (the time form at
        speed V, ``dr/dt = -2 pi n00 V r + 2 pi n0 sqrt(Gd(n0) V) W(t)``, is the same process),
        discretised exactly as an Ornstein-Uhlenbeck process, so its one-sided PSD is
        ``Gd(n0) n0^2 / (n^2 + n00^2)``: ISO's slope above n00, flat below. It models
        ``w = 2`` only (a first-order filter of white noise).
    n_profiles : int, optional
        Return ``(n_profiles, n)`` independent profiles instead of one ``(n,)``.
    gd_n0 : float, optional
        Override Gd(n0), m^3 (default: the class's geometric mean).
    n00 : float
        Low cut-off of the white-noise model, cycles/m.
    waviness : float
        ISO 8608's ``w`` of ``Gd(n) = Gd(n0) (n/n0)**-w``, ``1 <= w <= 4``. The default 2 is
        the standard's (and gives, for the same ``rng``, the same numbers as before the
        argument existed). ``"white_noise"`` accepts 2 only.

    Returns
    -------
    ndarray
        Elevation, m, of shape ``(n,)`` or ``(n_profiles, n)``.
    """
    level = GD_N0[_check_class(road_class)] if gd_n0 is None else _checks.positive("gd_n0", gd_n0)
    n = n_points(length, dx)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    w = check_waviness(waviness)
    if method == "white_noise" and w != WAVINESS:
        raise ValueError(
            f"waviness must be 2 with method='white_noise' (its first-order filter has ISO's "
            f"slope 2 only), got {waviness!r}; use method='spectral' for other slopes"
        )
    shape = (1 if n_profiles is None else int(n_profiles),)
    if shape[0] < 1:
        raise ValueError(f"n_profiles must be >= 1, got {n_profiles}")
    if method == "spectral":
        if dx > 1.0 / (2.0 * ISO_BAND[1]):
            raise ValueError(
                f"dx must be <= {1 / (2 * ISO_BAND[1]):.4f} m to resolve the ISO band up to 2.83 cycles/m, got {dx}"
            )
        import scipy.fft  # deferred: the workflow's DAG imports this module, not the FFT

        nfft = scipy.fft.next_fast_len(n, real=True)
        freqs = scipy.fft.rfftfreq(nfft, d=dx)
        dn = freqs[1]
        keep = (freqs >= ISO_BAND[0]) & (freqs <= ISO_BAND[1])
        amp = np.zeros_like(freqs)
        amp[keep] = np.sqrt(2.0 * psd_level(freqs[keep], level, w) * dn)
        phase = rng.uniform(0.0, 2.0 * np.pi, size=shape + freqs.shape)
        spectrum = 0.5 * nfft * amp * np.exp(1j * phase)
        out = scipy.fft.irfft(spectrum, n=nfft, axis=-1)[..., :n]
    else:
        n00 = _checks.positive("n00", n00)
        a = 2.0 * np.pi * n00
        q = 2.0 * np.pi**2 * N0**2 * level  # two-sided intensity of the driving noise
        phi = math.exp(-a * dx)
        step_sd = math.sqrt(q * (1.0 - phi**2) / (2.0 * a))
        xi = rng.standard_normal(shape + (n,))
        xi[..., 0] *= math.sqrt(q / (2.0 * a)) / step_sd  # start in the stationary state
        from scipy import (
            signal as sps,  # deferred: scipy.signal costs ~1 s of start-up per workflow job
        )

        out = sps.lfilter([step_sd], [1.0, -phi], xi, axis=-1)
    return out[0] if n_profiles is None else out


def taper(road: np.ndarray, dx: float, length: float) -> np.ndarray:
    """Raise a profile smoothly from zero over its first ``length`` metres (half-cosine).

    Parameters
    ----------
    road : ndarray
        Elevation, m, shape ``(n,)`` or ``(samples, n)``.
    dx : float
        Spacing, m.
    length : float
        Taper length, m (0 returns a copy).

    Returns
    -------
    ndarray
        The profile, ``road[..., 0] == 0``, unchanged after ``length`` m.
    """
    road = _checks.finite_signal("road", road)
    dx = _checks.positive("dx", dx)
    if not (math.isfinite(length) and length >= 0):
        raise ValueError(f"taper length must be finite and >= 0 m, got {length}")
    m = min(int(round(length / dx)), road.shape[-1])
    out = road.copy()
    if m > 0:
        out[..., :m] *= 0.5 - 0.5 * np.cos(np.pi * np.arange(m) / m)
    return out


def psd(road: np.ndarray, dx: float, nperseg: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Welch estimate of the one-sided displacement PSD (``scipy.signal.welch``, Hann, 50 %).

    Parameters
    ----------
    road : ndarray
        Elevation, m, shape ``(n,)`` or ``(samples, n)``.
    dx : float
        Spacing, m.
    nperseg : int, optional
        Segment length in samples (default: ``min(n, 4096)``).

    Returns
    -------
    n : ndarray
        Spatial frequency, cycles/m.
    gd : ndarray
        PSD, m^3, shape ``(len(n),)`` or ``(samples, len(n))``.
    """
    # C order: scipy's FFT of a strided batch (a window cut from longer runs) rounds some
    # rows differently from the same rows on their own, and a sample's PSD must not depend
    # on the other samples of its batch
    road = np.ascontiguousarray(_checks.finite_signal("road", road, min_length=8))
    dx = _checks.positive("dx", dx)
    nperseg = min(road.shape[-1], 4096) if nperseg is None else min(int(nperseg), road.shape[-1])
    from scipy import (
        signal as sps,  # deferred: scipy.signal costs ~1 s of start-up per workflow job
    )

    return sps.welch(road, fs=1.0 / dx, nperseg=nperseg, detrend=_detrend_linear, axis=-1)


def _detrend_linear(seg: np.ndarray) -> np.ndarray:
    """Each segment (last axis) minus its least-squares line, in closed form.

    Equal to ``scipy.signal.detrend(seg, type="linear")`` to rounding, but computed segment
    by segment: scipy's is one least-squares solve over every segment of the batch, whose
    rounding depends on the batch size, and a sample's PSD must not (shard_size would change
    its metrics in the last bit).
    """
    t = np.arange(seg.shape[-1], dtype=float)
    t -= t.mean()
    slope = np.sum(seg * t, axis=-1, keepdims=True) / np.dot(t, t)
    return seg - seg.mean(axis=-1, keepdims=True) - slope * t


def fit_power_law(
    road: np.ndarray, dx: float, band: tuple[float, float] = (0.05, 1.0), nperseg: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Fit ``Gd(n) = Gd(n0) (n/n0)**w`` to the Welch PSD in ``band`` by log-log least squares.

    Returns
    -------
    gd_n0 : ndarray
        Fitted level at n0, m^3 (scalar array for 1-D input).
    slope : ndarray
        Fitted exponent ``w`` (ISO 8608: -2).
    """
    lo, hi = _checks.band("band", band, lower=0.0)
    n, g = psd(road, dx, nperseg)
    sel = (n >= lo) & (n <= hi) & (n > 0)
    if sel.sum() < 3:
        raise ValueError(
            f"band {band} holds {sel.sum()} PSD bins; use a longer profile or a wider band"
        )
    x = np.log(n[sel] / N0)
    g = np.compress(
        sel, g, axis=-1
    )  # C-ordered (a boolean index would give F order): batch-invariant sums
    y = np.log(np.maximum(g, np.finfo(float).tiny))
    xm = x.mean()
    slope = ((y - y.mean(axis=-1, keepdims=True)) * (x - xm)).sum(axis=-1) / ((x - xm) ** 2).sum()
    # E[log] of a Welch estimate is biased low; the level is taken as the mean of G (n/n0)^-w.
    level = np.mean(g * np.exp(-slope[..., None] * x), axis=-1)
    return level, slope


def fit_waviness(
    road: np.ndarray, dx: float, band: tuple[float, float] = (0.05, 1.0), nperseg: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Fit ISO 8608's general law ``Gd(n) = Gd(n0) (n/n0)**-w``: level and waviness.

    The same log-log least-squares fit of the Welch PSD as :func:`fit_power_law`, with the
    exponent in ISO's convention (``w > 0``; 2 for the standard's classes).

    Parameters
    ----------
    road : ndarray
        Elevation, m, shape ``(n,)`` or ``(samples, n)``.
    dx : float
        Spacing, m.
    band : (float, float)
        Spatial frequency band of the fit, cycles/m.
    nperseg : int, optional
        Welch segment length in samples (default: ``min(n, 4096)``).

    Returns
    -------
    gd_n0 : ndarray
        Fitted Gd(n0), m^3 (0-D for 1-D input).
    waviness : ndarray
        Fitted ``w`` (dimensionless), same shape.
    """
    level, slope = fit_power_law(road, dx, band, nperseg)
    return level, -slope


MIN_FILTER_GAIN = 0.5
"""Bins where a known filter's power gain is below this are left out of :func:`fit_gd_n0`."""


def fit_gd_n0(
    road: np.ndarray,
    dx: float,
    band: tuple[float, float] = (0.05, 1.0),
    nperseg: int | None = None,
    gain=None,
) -> np.ndarray:
    """Fit Gd(n0) with the ISO slope -2 fixed: the mean of ``G(n) (n/n0)**2`` over ``band``.

    Each Welch bin gives an unbiased estimate of Gd(n0) under the ISO law, so their mean is
    unbiased too (a log-domain fit would be biased low). A profile that went through a known
    filter (``gain``) has each bin divided by the filter's power gain, and the bins where that
    is below :data:`MIN_FILTER_GAIN` left out.

    Parameters
    ----------
    road : ndarray
        Elevation, m, shape ``(n,)`` or ``(samples, n)``.
    dx : float
        Spacing, m.
    band : (float, float)
        Spatial frequency band of the fit, cycles/m.
    nperseg : int, optional
        Welch segment length in samples.
    gain : callable, optional
        ``gain(n)``: the power gain ``|H(n)|^2`` of a filter the profile went through (e.g.
        the confinement to the road's band, :func:`roadest.recording.band_gain` squared), of
        the spatial frequency n in cycles/m.

    Returns
    -------
    ndarray
        Gd(n0), m^3, one value per profile (0-D for 1-D input).
    """
    lo, hi = _checks.band("band", band, lower=0.0)
    n, g = psd(road, dx, nperseg)
    sel = (n >= lo) & (n <= hi) & (n > 0)
    if gain is not None:
        h = np.asarray(gain(n), dtype=float)
        sel &= h >= MIN_FILTER_GAIN
        g = g / np.where(sel, h, 1.0)
    if sel.sum() < 1:
        raise ValueError(
            f"band {band} holds no PSD bin at this length and nperseg; use a longer profile"
        )
    # np.compress keeps the rows C-ordered; a boolean index gives an F-ordered block, which numpy
    # sums in another order for each batch size (a sample's Gd(n0) must not depend on it).
    return np.mean(np.compress(sel, g, axis=-1) * (n[sel] / N0) ** 2, axis=-1)


def classify(gd_n0):
    """ISO 8608 class of a Gd(n0) value.

    Parameters
    ----------
    gd_n0 : float or array_like
        Gd(n0), m^3, > 0.

    Returns
    -------
    str or ndarray of str
        ``"A"`` (below 32e-6 m^3) to ``"H"`` (131072e-6 m^3 and above); classes are half-open
        ``[lower, upper)``.
    """
    arr = np.asarray(gd_n0, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"gd_n0 must be finite and > 0 m^3, got {gd_n0!r}")
    edges = np.array([LIMITS[c][1] for c in CLASSES[:-1]])
    idx = np.searchsorted(edges, arr, side="right")
    letters = np.array(list(CLASSES))[idx]
    return str(letters) if arr.ndim == 0 else letters
