"""Band confinement: a zero-phase band-pass of a drive's signals and the band each sensor holds.

See docs/recordings.md.
"""

from __future__ import annotations

import math

import numpy as np

from .conditioning import BAND_SPEED_QUANTILE, TOP_HZ, band_speed


def confine(signals: dict[str, np.ndarray], step: float, band: tuple[float, float]) -> dict:
    """Band-limit signals to ``band`` with a zero-phase filter whose gain does not depend on
    the sampling rate.

    The gain is that of a 4th-order analog Butterworth band-pass run forwards and backwards,
    ``|B(f)|^2`` (:func:`scipy.signal.butter` with ``analog=True``, evaluated by
    :func:`scipy.signal.freqs`; an 8th-order roll-off, no delay), applied to the FFT of each
    signal extended by its mirror image (as ``wiener`` extends a run, so that the periodic
    FFT sees no jump at the ends). Its upper edge is held below 40 % of the sampling rate
    (what a logger's anti-alias filter leaves). A digital Butterworth (bilinear transform,
    :func:`scipy.signal.sosfiltfilt`) would move its knee with the rate: with the upper edge
    at 20 Hz it keeps 0.75 of an 18 Hz tone at 99.6 Hz and 0.95 at 49.8 Hz, and its start and end
    transients last a number of samples, not of seconds; the same drive logged at two rates
    would then be confined differently at the top of the band, where a phone's estimated road
    holds much of its IRI (tests/test_confine.py).

    Parameters
    ----------
    signals : dict of ndarray
        Signals sampled every ``step``, each of shape ``(n,)``.
    step : float
        Sample spacing: s for signals in time (``band`` in Hz), m for a profile in distance
        (``band`` in cycles/m).
    band : (float, float)
        Lower and upper edge, in the inverse unit of ``step``.

    Returns
    -------
    dict of ndarray
        The band-limited signals, mean removed.
    """
    import scipy.fft

    low, high = float(band[0]), min(float(band[1]), 0.4 / step)
    if not 0.0 < low < high:
        raise ValueError(f"the band {band} must have 0 < low < high <= 0.4 / step = {0.4 / step:g}")
    out, gains = {}, {}  # the gain once per length
    for k, v in signals.items():
        v = np.asarray(v, dtype=float)
        v = v - np.mean(v)
        n = v.size
        if n not in gains:
            gains[n] = band_gain(scipy.fft.rfftfreq(2 * n, step), (low, high))
        mirrored = np.concatenate([v, v[::-1]])
        out[k] = scipy.fft.irfft(scipy.fft.rfft(mirrored) * gains[n], 2 * n)[:n]
    return out


def band_gain(f: np.ndarray, band: tuple[float, float], order: int = 4) -> np.ndarray:
    """The zero-phase gain ``|B(f)|^2`` of an analog Butterworth band-pass run forwards and
    backwards: the same at every sampling rate (:func:`confine`).

    Parameters
    ----------
    f : ndarray
        Frequencies, in the unit of ``band`` (Hz, or cycles/m).
    band : (float, float)
        Lower and upper edge (-6 dB each after the two passes).
    order : int
        Order of each pass (:func:`scipy.signal.butter` with ``analog=True``).

    Returns
    -------
    ndarray
        The gain, 0 to 1, of ``f``'s shape.
    """
    from scipy import signal

    b, a = signal.butter(order, (2 * np.pi * band[0], 2 * np.pi * band[1]), "bandpass", analog=True)
    return np.abs(signal.freqs(b, a, 2 * np.pi * np.asarray(f, dtype=float))[1]) ** 2


def signal_band(
    band: tuple[float, float], speed: np.ndarray, dt: float, sensors, top: bool = True
) -> tuple[float, float]:
    """The band in time, Hz, that holds a road's wavenumber ``band`` at a stretch's speeds.

    From ``band[0]`` times the stretch's low speed (its 5 % quantile) to ``band[1]`` times
    its high speed (95 %). With the wheel's sensors recorded (``a2`` or ``deflection``) the
    upper edge is not applied (``inf``): above the road's band they hold the wheel's
    resonance, from which an estimator such as ``adaptive`` identifies the car, and the
    estimate is still confined in distance afterwards. With ``a1`` alone (a phone) the upper
    edge keeps what the logger records of the engine and the holder out of the estimate,
    unless ``top`` is False (an estimator that identifies the car from the wheel's resonance
    and reads the sensor's noise floor above the band, such as ``adaptive``).

    Parameters
    ----------
    band : (float, float)
        Wavenumber band, cycles/m.
    speed : ndarray
        The stretch's speed, m/s.
    sensors : iterable of str
        The recorded sensors.
    top : bool
        Apply the upper edge with ``a1`` alone.

    Returns
    -------
    (float, float)
        Lower and upper edge, Hz (the upper may be ``inf``).
    """
    low = band[0] * band_speed(speed)
    if not top or set(sensors) - {"a1"}:
        return low, math.inf
    return low, min(band[1] * band_speed(speed, 1.0 - BAND_SPEED_QUANTILE), TOP_HZ)


DX_M = 0.05
"""Spacing of the distance grid the estimated road is resampled onto, m (the study's dx_m)."""
MAX_UPSAMPLE = 64
"""Largest factor by which :func:`to_distance_grid` upsamples a road in time before interpolating."""


def grid_range(start_m: float, end_m: float, dx: float, margin_m: float = 0.0) -> tuple[int, int]:
    """Indices ``[k0, k1)`` of the grid ``x = k dx`` inside ``[start_m + margin, end_m - margin]``."""
    k0 = int(math.ceil((start_m + margin_m) / dx - 1e-9))
    k1 = int(math.floor((end_m - margin_m) / dx + 1e-9)) + 1
    return k0, max(k0, k1)


def to_distance_grid(
    distance: np.ndarray, road: np.ndarray, dx: float = DX_M
) -> tuple[int, np.ndarray]:
    """Resample a road estimated in time onto the distance grid ``x = k dx``.

    Linear interpolation from samples ``v dt`` apart attenuates wavelengths of a few times
    ``v dt`` (its gain is ``sinc^2(n v dt)``: at 100 Hz and 15 m/s, 0.15 m apart, a quarter
    of the power at 2 cycles/m, where the IRI still looks). So the road is first upsampled in
    time by the integer factor that brings the samples within ``dx / 3`` of each other
    (:func:`scipy.signal.resample_poly`, a band-limited polyphase FIR interpolator; at most
    :data:`MAX_UPSAMPLE`), then interpolated to the grid with :func:`numpy.interp`. Measured
    on a 100 Hz, a1-only recording at 15 m/s (four class C roads, ``wiener``): IRI per 100 m
    5.2 % low with linear interpolation alone, 4.0 % with the upsampling (the rest is the road
    above the recording's Nyquist, 3.3 cycles/m).

    Parameters
    ----------
    distance : ndarray
        Distance of each time sample, m, strictly increasing.
    road : ndarray
        Road at each time sample, m.
    dx : float
        Grid spacing, m.

    Returns
    -------
    k0 : int
        Grid index of the first value (its distance is ``k0 dx``).
    values : ndarray
        The road at ``(k0 + j) dx`` for every grid point within ``distance``, m.
    """
    from scipy import signal

    distance = np.asarray(distance, dtype=float)
    road = np.asarray(road, dtype=float)
    up = min(MAX_UPSAMPLE, max(1, int(math.ceil(np.max(np.diff(distance)) / (dx / 3) - 1e-9))))
    if up > 1:
        n = (distance.size - 1) * up + 1
        mean = road.mean()
        road = signal.resample_poly(road - mean, up, 1)[:n] + mean
        distance = np.interp(np.arange(n) / up, np.arange(distance.size), distance)
    k0, k1 = grid_range(float(distance[0]), float(distance[-1]), dx)
    return k0, np.interp(np.arange(k0, k1) * dx, distance, road)
