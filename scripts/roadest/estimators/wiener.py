"""``wiener``: regularised (Wiener) inversion of the nominal model's road-to-a1 response.

Blind: it sees only the sprung-mass acceleration ``a1`` and the nominal car.

Method, per sample, over the whole run at once (vectorised over samples):

1. ``A(f)``: FFT of the mean-removed ``a1`` extended by its mirror image (``extension=
   "reflect"``, length ``2 n``): the periodic FFT then sees no jump at the end of the run,
   which a nearly double-integrating inverse would spread over the last tens of metres
   (``extension="zero"``, zero padding to ``2 n``, is the option; measured on clean class C
   data at 15 m/s: 0.1 % error with the mirror, about 3 % with zeros).
2. ``H(f)``: road-to-a1 transfer function of the nominal car
   (:func:`roadest.vehicle.frequency_response`), by default at the bilinear-warped
   frequency, which is exactly the discrete response of the Newmark recording
   (``warp=False``: the continuous one).
3. Noise floor ``N``: mean periodogram of ``a1`` between 50 % and 95 % of the Nyquist
   frequency (``noise_band_hz``), where a road-excited quarter-car has no response left
   (one-sided PSD, so ``N = 2 sigma^2 dt`` for white noise of variance ``sigma^2``).
4. Road prior ``S_r(f) = Gd(n0) n0^2 V / f^2``: the ISO 8608 slope, with the level
   ``Gd(n0)`` fitted from the data by the method of moments,
   ``Gd = sum(P - N) / sum(|H|^2 n0^2 V / f^2)`` over the bins of the spatial band
   ``fit_band`` (default 0.05 to 1 cycles/m).
5. Road: ``R(f) = conj(H) S_r / (|H|^2 S_r + N) A(f)``, inverse FFT, cut to the run. The
   DC term is set to zero (the mean road height is unobservable from accelerations).

Nothing here uses the true road or the true noise level. Where the data carry no noise at
all, ``N`` is floored at 1e-10 of the peak modelled signal PSD (a numerical floor only).
The info dict reports the fitted ``gd_n0`` (m^3) and ``noise_std`` (estimated sensor noise
standard deviation, m/s^2) per sample.
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from ..vehicle import QuarterCar
from . import _spectral, register


def wiener_road(
    a1: np.ndarray,
    dt: float,
    speed: float,
    car: QuarterCar,
    *,
    extension: str = "reflect",
    warp: bool = True,
    noise_band_hz: tuple[float, float] | str | None = None,
    fit_band: tuple[float, float] = _spectral.FIT_BAND,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Wiener estimate of the road from the sprung-mass acceleration.

    Parameters
    ----------
    a1 : ndarray
        Sprung-mass acceleration, m/s^2, shape ``(samples, n)``.
    dt : float
        Time step, s.
    speed : float
        Speed, m/s.
    car : QuarterCar
        Nominal vehicle (scalar fields).
    extension : {"reflect", "zero"}
        How the run is extended for the periodic FFT (see the module docstring).
    warp : bool
        Use the bilinear-warped (Newmark-exact) transfer function.
    noise_band_hz : (float, float) or "none", optional
        Band of the noise-floor estimate, Hz (default 50 % to 95 % of Nyquist); ``"none"``
        for a recording confined to the road's band (:func:`roadest.estimators._spectral.noise_floor`).
    fit_band : (float, float)
        Spatial band of the road-level fit, cycles/m.

    Returns
    -------
    road : ndarray
        Road elevation, m, shape of ``a1``.
    info : dict
        ``gd_n0`` (m^3) and ``noise_std`` (m/s^2), ``(samples,)``.
    """
    m = _spectral.data_model(
        a1,
        dt,
        speed,
        car,
        "a1",
        extension=extension,
        warp=warp,
        noise_band_hz=noise_band_hz,
        fit_band=fit_band,
    )
    H, S = m["H"][None, :], m["prior"]
    gain = np.conj(H) * S / (np.abs(H) ** 2 * S + m["noise"][:, None])
    gain[:, 0] = 0.0
    road = scipy.fft.irfft(gain * m["X"], n=m["nfft"], axis=-1)[:, : m["n"]]
    return road, {"gd_n0": m["gd_n0"], "noise_std": np.sqrt(m["noise"] / (2.0 * dt))}


@register("wiener", sensors=("a1",))
def wiener(observed, dt, speed, car, truth=None, **options):
    """Registry entry: see the module docstring; options are those of :func:`wiener_road`."""
    return wiener_road(observed["a1"], dt, speed, car, **options)
