"""``calibrated``: the surveyor's way, a car calibrated on a known reference road, then the
scored recording inverted with the calibrated model. Blind: it never sees the scored road.

docs/modules.md (roadest.estimators.calibrated) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.optimize
import scipy.signal

from .. import calibration, halfcar, vehicle
from . import register
from .wiener import wiener_road

BAND_HZ = (0.5, 20.0)
"""Band of the quarter-car's frequency-response fit, Hz (kept below 0.4 x each drive's rate)."""
SEGMENT_S = 4.0
"""Welch segment of the quarter-car's frequency response, s."""
HALF_FIELDS = tuple(f.name for f in dataclasses.fields(halfcar.HalfCar))


def _drives(ref: dict, i: int) -> list[tuple[np.ndarray, float, float]]:
    k, out = 0, []
    while f"a1_{k}" in ref:
        a = np.asarray(ref[f"a1_{k}"][i], float)
        out.append((a[np.isfinite(a)], float(ref[f"dt_{k}"][i]), float(ref[f"speed_{k}"][i])))
        k += 1
    return out


def _half_nominal(ref: dict, i: int) -> halfcar.HalfCar:
    """The nominal half-car handed with sample ``i``'s reference drives."""
    vals = {f: float(ref[f"half_{f}"][i]) for f in HALF_FIELDS}
    if not math.isfinite(vals["holder_hz"]):
        vals["holder_hz"] = None
    return halfcar.HalfCar(**vals)


def fit_quarter(drives, profile: np.ndarray, dx: float, nominal: vehicle.QuarterCar):
    """m1 (kg), k1 (N/m), c1 (N s/m) of a quarter-car from drives over a known road (module
    docstring); returns ``(car, r2)`` with ``r2`` the weighted fit's ``1 - cost / cost0``."""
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


def _half_sample(a1, dt, speed, ref, i):
    nominal = _half_nominal(ref, i)
    profile, dx = np.asarray(ref["road"][i], float), float(ref["dx"][i])
    ds = [calibration.drive(a, d, speed=v) for a, d, v in _drives(ref, i)]
    cal = calibration.calibrate(ds, profile, dx, nominal, offsets_m=[0.0] * len(ds))
    x, road = calibration.estimate_profile(cal, a1, dt, speed=speed, dx=dx)
    t_x = speed * dt * np.arange(a1.size)
    out = np.interp(t_x, x, np.nan_to_num(road))
    fit = {"k": cal.car.k_front, "c": cal.car.c_front, "m": nominal.m_body, "gain": cal.gain}
    return out, fit, float(np.mean(cal.r2)), bool(cal.on_bound)


def _quarter_sample(a1, dt, speed, car, ref, i):
    profile, dx = np.asarray(ref["road"][i], float), float(ref["dx"][i])
    fitted, r2 = fit_quarter(_drives(ref, i), profile, dx, car.linearised())
    road, _ = wiener_road(a1[None, :], dt, speed, fitted)
    return road[0], {"k": fitted.k1, "c": fitted.c1, "m": fitted.m1, "gain": 1.0}, r2, False


@register("calibrated", sensors=("a1",), reference=True)
def calibrated(observed, dt, speed, car, truth=None, reference=None, **options):
    """Registry entry (module docstring): ``reference`` is required."""
    if reference is None:
        raise ValueError("estimator 'calibrated' needs its reference drives (option reference)")
    a1 = observed["a1"]
    n = a1.shape[0]
    road = np.zeros(a1.shape)
    keys = ("cal_m", "cal_k", "cal_c", "cal_gain", "cal_r2", "cal_on_bound")
    info = {k: np.full(n, np.nan) for k in keys}
    info["flag"] = np.zeros(n, bool)
    for i in range(n):
        if reference["half_model"][i] > 0.5:
            road[i], fit, r2, bound = _half_sample(a1[i], dt, speed, reference, i)
        else:
            road[i], fit, r2, bound = _quarter_sample(a1[i], dt, speed, car, reference, i)
        for k, v in fit.items():
            info[f"cal_{k}"][i] = v
        info["cal_r2"][i] = r2
        info["cal_on_bound"][i] = float(bound)  # reported; the estimate stands
    return road, info
