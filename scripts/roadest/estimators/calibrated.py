"""``calibrated``: the surveyor's way, a car calibrated on a known reference road, then the
scored recording inverted with the calibrated model. Blind: it never sees the scored road.

docs/modules.md (roadest.estimators.calibrated) has the model, the reasoning and the measurements.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import calibration, halfcar
from . import register
from .wiener import wiener_road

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
    fitted, r2 = calibration.fit_quarter(_drives(ref, i), profile, dx, car.linearised())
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
