"""``wiener``: regularised (Wiener) inversion of the nominal model's road-to-a1 response.

docs/modules.md (roadest.estimators.wiener) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.fft

from .. import iso8608, vehicle
from .. import spectral as _spectral
from ..vehicle import QuarterCar
from . import register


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
        for a recording confined to the road's band (:func:`roadest.spectral.noise_floor`).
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


def oracle_bound(
    observed: dict[str, np.ndarray],
    dt: float,
    speed: float,
    car: QuarterCar,
    gd_n0,
    noise_psd: dict[str, np.ndarray | float],
    *,
    waviness: float = 2.0,
    gain: Callable[[np.ndarray], np.ndarray] | None = None,
    force: np.ndarray | None = None,
    extension: str = "reflect",
) -> np.ndarray:
    """ORACLE, not an estimator: the multichannel Wiener filter given the truth.

    It is handed what no estimator may see: the *true* vehicle (per sample), the *true* road
    spectrum (ISO 8608, level ``gd_n0`` and slope ``waviness``) and the
    *true* white-noise PSD of every sensor. Its error is the floor that identifying the
    vehicle and the spectra from the recording can at best reach on the same data (the
    minimum mean-square error linear estimate of a Gaussian road); results computed with it
    must be labelled as an oracle. It is not registered.

    Per frequency bin, with the recorded spectra ``Z_k`` of the sensors ``k``, their responses
    to the road ``h_k`` (:func:`roadest.vehicle.frequency_response` of the true car, times
    ``gain``), noise PSDs ``N_k`` and the road's PSD in time ``S(f) = Gd(f / V) / V``, the
    road is ``R = S h^H (S h h^H + diag N)^-1 Z``, computed by the rank-one (Woodbury) form
    ``S sum_k conj(h_k) Z_k / N_k / (1 + S sum_k |h_k|^2 / N_k)``. Given a nonlinear
    suspension's true internal force (``force``), its response is first removed from ``Z``
    (:func:`force_response`). The run is extended as
    :func:`wiener_road` does (``extension``); the mean is set to zero. The power law holds at
    every frequency: a finite, tapered run holds some road outside ISO 8608's band, and a
    prior cut to the band costs 0.3 % of error on clean data (measured, a1 only, class C).

    Parameters
    ----------
    observed : dict
        Sensor (``"a1"``, ``"a2"``, ``"deflection"``) -> recording, m/s^2 or m, shape
        ``(samples, n)`` or ``(n,)``.
    dt : float
        Time step of the recording, s.
    speed : float
        Speed, m/s.
    car : QuarterCar
        The true vehicle: scalar fields, or per-sample fields of length ``samples``.
    gd_n0 : float or ndarray
        True road level Gd(n0), m^3 (scalar or ``(samples,)``).
    noise_psd : dict
        Sensor -> true one-sided noise PSD (``2 dt sigma^2`` for white noise of standard
        deviation ``sigma``), scalar or ``(samples,)``, in the sensor's unit squared per Hz.
    waviness : float
        True ISO 8608 slope ``w``.
    gain : callable, optional
        ``gain(f)`` (f in Hz) -> complex response common to every channel between the
        vehicle and the recording (a logger's anti-alias filter,
        :func:`roadest.logger_model.antialias_response`); None: 1.
    force : ndarray, optional
        True suspension force beyond the linear spring and mean damping, per unit sprung
        mass, m/s^2, shape of the recordings, on the wheel (minus it on the body): for an
        asymmetric damper ``(c_r - c_c) / 2 |d'| / m1``.
    extension : {"reflect", "zero"}
        How the run is extended for the periodic FFT (:func:`wiener_road`).

    Returns
    -------
    ndarray
        Road elevation, m, shape of the recordings.
    """
    sensors = [s for s in ("a1", "a2", "deflection") if s in observed]
    if not sensors or set(observed) - set(sensors):
        raise ValueError("observed must map some of a1, a2, deflection to recordings")
    if set(noise_psd) != set(sensors):
        raise ValueError(f"noise_psd must give the noise PSD of exactly {', '.join(sensors)}")
    x = {s: np.atleast_2d(np.asarray(observed[s], dtype=float)) for s in sensors}
    n = x[sensors[0]].shape[-1]
    f = None
    num = den = 0.0
    for s in sensors:
        xe, nfft = _spectral.extend(x[s], extension)
        Z = scipy.fft.rfft(xe, n=nfft, axis=-1)
        if f is None:
            f = scipy.fft.rfftfreq(nfft, dt)
            h_all = vehicle.frequency_response(car, f)
            g = 1.0 if gain is None else gain(f)
            if force is not None:
                phi = np.atleast_2d(np.asarray(force, dtype=float))
                Phi = scipy.fft.rfft(_spectral.extend(phi, extension)[0], n=nfft, axis=-1)
                g_all = force_response(car, f)
        if force is not None:
            Z = Z - np.atleast_2d(g_all[s] * g) * Phi
        h = np.atleast_2d(h_all[s] * g)
        N = np.asarray(noise_psd[s], dtype=float).reshape(-1, 1)
        num = num + np.conj(h) * Z / N
        den = den + np.abs(h) ** 2 / N
    S = np.zeros((np.size(gd_n0), f.size))
    S[:, 1:] = iso8608.psd_level(f[1:] / speed, 1.0, waviness) / speed
    S = S * np.asarray(gd_n0, dtype=float).reshape(-1, 1)
    R = S * num / (1.0 + S * den)
    R[:, 0] = 0.0
    road = scipy.fft.irfft(R, n=nfft, axis=-1)[:, :n]
    return road[0] if np.ndim(observed[sensors[0]]) == 1 else road


def force_response(car: QuarterCar, f: np.ndarray) -> dict[str, np.ndarray]:
    """Sensors' response to an internal suspension force per unit sprung mass (road at rest).

    With ``phi = F / m1`` (m/s^2) acting on the wheel and minus it on the body, the
    suspension impedance ``zs = k1 + c1 s`` and the tyre's ``zt = k2 + c2 s``, the equations
    of motion ``(m1 s^2 + zs) X1 - zs X2 = -m1 phi`` and ``-zs X1 + (m2 s^2 + zs + zt) X2 =
    m1 phi`` give ``X1 = -m1 (m2 s^2 + zt) phi / D`` and ``X2 = m1^2 s^2 phi / D`` with
    ``D = (m1 s^2 + zs)(m2 s^2 + zs + zt) - zs^2``.

    Parameters
    ----------
    car : QuarterCar
        Vehicle (its linearisation for a nonlinear car); per-sample fields give a leading
        sample axis.
    f : ndarray
        Frequencies, Hz.

    Returns
    -------
    dict
        ``"a1"``, ``"a2"`` ((m/s^2) per m/s^2) and ``"deflection"`` (m per m/s^2).
    """
    s = 2j * np.pi * np.asarray(f, dtype=float)
    m1, m2, k1, k2, c1, c2 = (
        np.asarray(getattr(car, k), dtype=float)[..., None]
        if car.n_samples
        else float(getattr(car, k))
        for k in ("m1", "m2", "k1", "k2", "c1", "c2")
    )
    zs, zt = k1 + c1 * s, k2 + c2 * s
    det = (m1 * s**2 + zs) * (m2 * s**2 + zs + zt) - zs**2
    x1 = -m1 * (m2 * s**2 + zt) / det
    x2 = m1**2 * s**2 / det
    return {"a1": s**2 * x1, "a2": s**2 * x2, "deflection": x1 - x2}
