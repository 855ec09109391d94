"""Spectral helpers shared by the model-based estimators (private).

docs/modules.md (roadest.spectral) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from . import iso8608
from .vehicle import QuarterCar, frequency_response

NOISE_BAND_NYQUIST = (0.5, 0.95)
"""Default band of the noise-floor estimate, as fractions of the Nyquist frequency."""
FIT_BAND = (0.05, 1.0)
"""Default spatial band (cycles/m) in which the road level Gd(n0) is fitted."""
MIN_NOISE_REL = 1e-10
"""Floor of the noise PSD relative to the peak modelled signal PSD (numerical regularisation)."""


EXTENSIONS = ("reflect", "zero")


def extend(x: np.ndarray, extension: str = "reflect") -> tuple[np.ndarray, int]:
    """Mean-removed rows extended for a periodic FFT, and the FFT length.

    ``"reflect"``: the run followed by its mirror image (even extension, ``2 n`` points), so
    the periodic FFT sees a continuous signal with no jump at the end of the run; it is then
    zero-padded to a fast FFT length (the mirror ends on the first value, zero for a vehicle
    that starts at rest, so the padding adds no jump either). ``"zero"``: the run
    zero-padded to a fast length >= ``2 n``; the jump to zero at the end leaks into every
    bin, and a nearly double-integrating inverse turns it into errors over the last tens of
    metres (measured: mean 3 % instead of 0.1 % on clean class C data at 15 m/s).
    """
    if extension not in EXTENSIONS:
        raise ValueError(f"extension must be one of {EXTENSIONS}, got {extension!r}")
    x = x - x.mean(axis=-1, keepdims=True)
    n = x.shape[-1]
    m = scipy.fft.next_fast_len(2 * n, real=True)
    m += m % 2
    if extension == "reflect":
        return np.concatenate([x, x[..., ::-1]], axis=-1), m
    return x, m


def frequencies(nfft: int, dt: float) -> np.ndarray:
    """One-sided frequency grid of an FFT of length ``nfft``, Hz."""
    return scipy.fft.rfftfreq(nfft, d=dt)


def response(
    car: QuarterCar, f: np.ndarray, dt: float, sensor: str = "a1", warp: bool = True
) -> np.ndarray:
    """Road-to-sensor transfer function of ``car`` on the FFT grid ``f`` (Hz).

    Parameters
    ----------
    car : QuarterCar
        Nominal vehicle, scalar fields.
    f : ndarray
        Frequencies, Hz, in ``[0, 1 / (2 dt)]``.
    dt : float
        Time step, s.
    sensor : str
        ``"a1"``, ``"a2"`` or ``"deflection"``.
    warp : bool
        If True, evaluate the continuous transfer function at the bilinear (Tustin) warped
        frequency ``tan(pi f dt) / (pi dt)``: this is exactly the discrete transfer function
        of a constant-step Newmark (average acceleration) recording. If False, the continuous
        one (right for a recording that was low-pass filtered and sampled). Below 20 Hz at
        dt = 1e-3 s the two differ by less than 0.2 %.

    Returns
    -------
    ndarray
        Complex gain, sensor unit per m, shape of ``f``.
    """
    fw = np.tan(np.pi * np.minimum(f * dt, 0.5 - 1e-9)) / (np.pi * dt) if warp else f
    return frequency_response(car, fw)[sensor]


def periodogram(x: np.ndarray, dt: float, nfft: int) -> tuple[np.ndarray, np.ndarray]:
    """FFT (length ``nfft``) and one-sided periodogram of each (already extended) row.

    Returns
    -------
    X : ndarray
        ``rfft`` of the rows, ``(samples, nfft // 2 + 1)``.
    P : ndarray
        ``2 dt |X|^2 / m`` with ``m = min(nfft, len(row))`` the points that hold data,
        (unit of x)^2 / Hz.
    """
    X = scipy.fft.rfft(x, n=nfft, axis=-1)
    return X, 2.0 * dt * np.abs(X) ** 2 / min(nfft, x.shape[-1])


def noise_floor(
    P: np.ndarray, f: np.ndarray, dt: float, band_hz: tuple[float, float] | None = None
) -> np.ndarray:
    """White-noise PSD estimated from the high-frequency end of a periodogram.

    Parameters
    ----------
    P : ndarray
        One-sided periodogram, ``(samples, nf)``.
    f : ndarray
        Its frequencies, Hz.
    dt : float
        Time step, s.
    band_hz : (float, float) or "none", optional
        Band of the estimate, Hz (default: 50 % to 95 % of the Nyquist frequency, where a
        road-excited quarter-car's acceleration is orders of magnitude below any realistic
        sensor noise: its gain falls as 1/f past the wheel hop and the road PSD as 1/f^2).
        ``"none"``: no floor is estimated (zeros; :func:`data_model` keeps its numerical
        floor), for a recording already confined to the road's band, where the car's inverse
        is bounded and what lies above the band is not the sensor's noise.

    Returns
    -------
    ndarray
        Mean periodogram over the band, (unit)^2/Hz, ``(samples,)``; an unbiased estimate of
        the one-sided noise PSD ``2 sigma^2 dt`` when the band holds noise only.
    """
    if isinstance(band_hz, str):
        if band_hz != "none":
            raise ValueError(
                f"noise_band_hz must be a (low, high) band in Hz or 'none', got {band_hz!r}"
            )
        return np.zeros(P.shape[:-1])
    nyq = 0.5 / dt
    lo, hi = (
        (NOISE_BAND_NYQUIST[0] * nyq, NOISE_BAND_NYQUIST[1] * nyq) if band_hz is None else band_hz
    )
    sel = (f >= lo) & (f <= hi)
    if sel.sum() < 8:
        raise ValueError(
            f"noise_band_hz {band_hz} holds {sel.sum()} FFT bins (need >= 8) below Nyquist {nyq} Hz"
        )
    return np.compress(sel, P, axis=-1).mean(
        axis=-1
    )  # compress keeps rows C-ordered: batch-invariant sums


def road_shape(f: np.ndarray, speed: float) -> np.ndarray:
    """ISO 8608 road PSD in time per unit Gd(n0): ``n0^2 V / f^2`` (s), 0 at f = 0."""
    out = np.zeros_like(f)
    out[1:] = iso8608.N0**2 * speed / f[1:] ** 2
    return out


def road_level(
    P: np.ndarray,
    f: np.ndarray,
    gain2: np.ndarray,
    noise: np.ndarray,
    speed: float,
    band: tuple[float, float] = FIT_BAND,
) -> np.ndarray:
    """Fit Gd(n0) (m^3) so that ``|H|^2 S_r + N`` matches the periodogram in ``band``.

    Method of moments with the ISO slope fixed: ``Gd = sum(P - N) / sum(|H|^2 n0^2 V / f^2)``
    over the bins whose spatial frequency ``f / V`` lies in ``band`` (cycles/m); unbiased
    when the model holds. Clipped to a tiny positive value.

    Parameters
    ----------
    P : ndarray
        Periodogram of the sensor, ``(samples, nf)``.
    f : ndarray
        Frequencies, Hz.
    gain2 : ndarray
        ``|H(f)|^2`` of the nominal model, shape ``(nf,)``.
    noise : ndarray
        Noise PSD per sample, ``(samples,)``.
    speed : float
        Speed, m/s.
    band : (float, float)
        Spatial fit band, cycles/m.
    """
    sel = (f >= band[0] * speed) & (f <= band[1] * speed)
    if sel.sum() < 4:
        raise ValueError(f"fit band {band} cycles/m holds {sel.sum()} FFT bins; use a longer run")
    u = gain2[sel] * road_shape(f[sel], speed)
    g = (np.compress(sel, P, axis=-1) - noise[:, None]).sum(axis=-1) / u.sum()  # (as above)
    return np.maximum(g, 1e-30)


def data_model(
    x: np.ndarray,
    dt: float,
    speed: float,
    car: QuarterCar,
    sensor: str = "a1",
    *,
    extension: str = "reflect",
    warp: bool = True,
    noise_band_hz: tuple[float, float] | None = None,
    fit_band: tuple[float, float] = FIT_BAND,
) -> dict[str, np.ndarray]:
    """Everything a spectral inversion needs, estimated from the data and the nominal car.

    Returns
    -------
    dict
        ``X`` (FFT), ``P`` (periodogram), ``f`` (Hz), ``H`` (nominal transfer function),
        ``noise`` (one-sided noise PSD per sample, floored at :data:`MIN_NOISE_REL` of the
        peak modelled signal PSD), ``gd_n0`` (fitted road level, m^3), ``prior`` (road PSD
        ``S_r`` per sample, m^2/Hz), ``nfft`` and ``n``.
    """
    n = x.shape[-1]
    xe, nfft = extend(x, extension)
    f = frequencies(nfft, dt)
    X, P = periodogram(xe, dt, nfft)
    H = response(car, f, dt, sensor, warp)
    gain2 = np.abs(H) ** 2
    noise = noise_floor(P, f, dt, noise_band_hz)
    gd = road_level(P, f, gain2, noise, speed, fit_band)
    shape = road_shape(f, speed)
    peak = gd * np.max(gain2 * shape)
    noise = np.maximum(noise, MIN_NOISE_REL * peak)
    return {
        "X": X,
        "P": P,
        "f": f,
        "H": H,
        "noise": noise,
        "gd_n0": gd,
        "prior": gd[:, None] * shape,
        "nfft": nfft,
        "n": n,
    }
