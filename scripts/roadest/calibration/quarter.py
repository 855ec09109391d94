"""Calibrate a quarter-car on drives over a known road: m1, k1 and c1 from the frequency response.

The known-road frequency response ``H(f) = S_ra(f) / S_rr(f)`` (Welch, :data:`SEGMENT_S`
segments) of each drive, the road under the tyre ``r`` and the recorded ``a1``, is fitted by
least squares against :func:`roadest.vehicle.frequency_response`'s ``a1`` (relative error
weighted by the square root of the coherence, over :data:`BAND_HZ`); m2, k2 and c2 stay the
nominal car's (the tyre is taken as given).
"""

from __future__ import annotations

import numpy as np
import scipy.optimize
import scipy.signal

from .. import vehicle

BAND_HZ = (0.5, 20.0)
"""Band of the quarter-car's frequency-response fit, Hz (kept below 0.4 x each drive's rate)."""
SEGMENT_S = 4.0
"""Welch segment of the quarter-car's frequency response, s."""


def fit_quarter(drives, profile: np.ndarray, dx: float, nominal: vehicle.QuarterCar):
    """m1 (kg), k1 (N/m), c1 (N s/m) of a quarter-car from drives over a known road (module
    docstring).

    Parameters
    ----------
    drives : list of (ndarray, float, float)
        Per drive: the recorded a1 (m/s^2), its time step (s) and its constant speed (m/s),
        each starting at the road's start.
    profile : ndarray
        The known road, m, at ``x = j dx``.
    dx : float
        Its spacing, m.
    nominal : QuarterCar
        Starting point (scalar fields) and the tyre's m2, k2, c2.

    Returns
    -------
    car : QuarterCar
        The nominal car with the fitted m1, k1, c1 (bounded to ``exp(+-2.5)`` times nominal).
    r2 : float
        The weighted fit's ``1 - cost / cost0`` (cost0 at the nominal car).
    """
    f_all, h_all, w_all = [], [], []
    for a, dt, v in drives:
        r = vehicle.road_to_time(profile, dx, v, dt, duration=(a.size - 1) * dt)
        nper = min(a.size, int(round(SEGMENT_S / dt)))
        f, pxy = scipy.signal.csd(r, a, fs=1 / dt, nperseg=nper)
        _, pxx = scipy.signal.welch(r, fs=1 / dt, nperseg=nper)
        _, coh = scipy.signal.coherence(r, a, fs=1 / dt, nperseg=nper)
        sel = (f >= BAND_HZ[0]) & (f <= min(BAND_HZ[1], 0.4 / dt))
        f_all.append(f[sel])
        h_all.append(pxy[sel] / pxx[sel])
        w_all.append(np.sqrt(np.clip(coh[sel], 0, 1)))
    f, h, w = (np.concatenate(x) for x in (f_all, h_all, w_all))
    x0 = np.log([nominal.m1, nominal.k1, nominal.c1])

    def residual(p):
        m1, k1, c1 = np.exp(p)
        hm = vehicle.frequency_response(nominal.replace(m1=m1, k1=k1, c1=c1), f)["a1"]
        e = w * (hm - h) / np.abs(h)
        return np.concatenate([e.real, e.imag])

    sol = scipy.optimize.least_squares(residual, x0, bounds=(x0 - 2.5, x0 + 2.5), method="trf")
    cost0 = 0.5 * np.sum(residual(x0) ** 2)
    m1, k1, c1 = np.exp(sol.x)
    return nominal.replace(m1=m1, k1=k1, c1=c1), float(1 - sol.cost / max(cost0, 1e-300))
