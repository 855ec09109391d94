"""Calibration from section IRIs: which fit holds across speeds, on half-cars of other shapes.

Each car is driven at 12 and 18 m/s over 1 km of a class C road whose IRI per 100 m section
is known (roadest.iri on the true profile, optionally with a profiler's error of
``--profiler-error`` per cent per section, drawn independently per section), simulated by
``halfcar.simulate`` at 500 Hz through the recorder's 100 Hz logger with 0.02 m/s^2 noise. It
is then calibrated five ways, all from the default sedan with the car's wheelbase (split
45 / 55): ``gain`` (one gain on the IRI of ``wiener`` on the paper's quarter-car, fitted on
both drives: ``calibration.calibrate_iri_gain``), ``speed``,
``halfcar`` and ``both`` (:func:`roadest.calibration.calibrate_iri`'s models), and
``profile`` (:func:`roadest.calibration.calibrate` on the reference profile itself). Each
calibration then surveys other roads, two each of classes B, C and D (500 m, four 100 m
sections each), at 10, 15 and 20 m/s, and the IRI per 100 m is scored against the true
profile's: mean and worst absolute error per speed. The target: 10 % mean, 20 % worst.

Run: ``python experiments/calibration_iri.py [--cars suv,small,van,estate] [--methods
gain,speed,halfcar,both,profile] [--profiler-error 3] [--seed 0] [--speeds 10,15,20]``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from roadest import calibration as cal
from roadest import estimators, halfcar, iso8608, logger_model, vehicle

DX, DT_SIM, RATE_HZ, NOISE = 0.05, 2e-3, 100.0, 0.02
CAL_SPEEDS, SURVEY_SPEEDS = (12.0, 18.0), (10.0, 15.0, 20.0)
CAL_X0, CAL_LENGTH = 10.0, 1080.0  # the calibration drives start at 10 m on the road, m
CAL_SECTIONS = [(40.0 + 100.0 * i, 140.0 + 100.0 * i) for i in range(10)]  # 1 km, drive m
SURVEY_X0, SURVEY_LENGTH = 20.0, 460.0
SURVEY_SECTIONS = [(50.0 + 100.0 * i, 150.0 + 100.0 * i) for i in range(4)]
METHODS = ("gain", "speed", "halfcar", "both", "profile")

CARS = {
    # The SUV of the calibration tests: the phone 0.3 m behind the centre of gravity on an
    # 11 Hz holder.
    "suv": halfcar.HalfCar(
        m_body=900.0, i_pitch=1900.0, a=1.30, b=1.50, k_front=36e3, c_front=2600.0,
        k_rear=40e3, c_rear=2500.0, k_tyre_front=250e3, k_tyre_rear=250e3, m_wheel_front=50.0,
        m_wheel_rear=45.0, c_tyre_front=100.0, c_tyre_rear=100.0, x_phone=-0.3,
        holder_hz=11.0, holder_zeta=0.08,
    ),
    # A small car, soft, the phone rigid on the dashboard 1.1 m ahead of the centre of gravity.
    "small": halfcar.HalfCar(
        m_body=480.0, i_pitch=620.0, a=0.95, b=1.45, k_front=21e3, c_front=1500.0,
        k_rear=17e3, c_rear=1200.0, k_tyre_front=180e3, k_tyre_rear=180e3, m_wheel_front=32.0,
        m_wheel_rear=28.0, c_tyre_front=50.0, c_tyre_rear=50.0, x_phone=1.1, holder_hz=None,
    ),
    # A van, heavy and stiff, the phone 1.2 m ahead on a 14 Hz holder.
    "van": halfcar.HalfCar(
        m_body=1250.0, i_pitch=3600.0, a=1.45, b=1.85, k_front=55e3, c_front=3800.0,
        k_rear=75e3, c_rear=4200.0, k_tyre_front=300e3, k_tyre_rear=320e3, m_wheel_front=60.0,
        m_wheel_rear=70.0, c_tyre_front=150.0, c_tyre_rear=150.0, x_phone=1.2,
        holder_hz=14.0, holder_zeta=0.12,
    ),
    # An estate, the phone rigid on the floor 0.4 m behind the centre of gravity.
    "estate": halfcar.SEDAN.replace(
        m_body=800.0, i_pitch=1000.0, a=1.1, b=1.6, k_front=30e3, c_front=2300.0,
        k_rear=22e3, c_rear=1500.0, k_tyre_front=230e3, m_wheel_front=45.0, x_phone=-0.4,
        holder_hz=None,
    ),
}  # fmt: skip


def record(car, prof, x0: float, speed: float, length: float, rng):
    """The phone's 100 Hz recording of ``length`` m at a constant speed from ``x0`` on
    ``prof``: (accel, dt)."""
    t = np.arange(int(length / speed / DT_SIM)) * DT_SIM
    res = halfcar.simulate(car, prof, DX, x0 + speed * t, DT_SIM)
    rec, dt = logger_model.record({"a1": res.phone}, DT_SIM, rate_hz=RATE_HZ)
    return rec["a1"] + NOISE * rng.standard_normal(rec["a1"].size), dt


def true_iri(prof, x0: float, sections) -> np.ndarray:
    """IRI (m/km) of ``prof`` over sections given in m from ``x0``."""
    xt = np.arange(prof.size) * DX - x0
    return cal.section_iri(xt[xt >= 0], prof[xt >= 0], sections)


def nominal_for(car: halfcar.HalfCar) -> halfcar.HalfCar:
    """What a user knows before calibrating: the sedan with the car's wheelbase."""
    return halfcar.SEDAN.replace(a=0.45 * car.wheelbase, b=0.55 * car.wheelbase)


def calibration_drives(car, seed: int, profiler_error_pct: float = 0.0):
    """The reference road, its drives at :data:`CAL_SPEEDS` and the sections' reference IRI
    (with the profiler's error): ``(prof, [(accel, dt, speed)], iri)``."""
    rng = np.random.default_rng(seed)
    prof = iso8608.taper(iso8608.profile("C", CAL_X0 + CAL_LENGTH + 20.0, DX, rng), DX, 5.0)
    drives = [(*record(car, prof, CAL_X0, v, CAL_LENGTH, rng), v) for v in CAL_SPEEDS]
    ref = true_iri(prof, CAL_X0, CAL_SECTIONS)
    ref = ref * (1.0 + 0.01 * profiler_error_pct * rng.standard_normal(ref.size))
    return prof, drives, ref


def uncalibrated_iri(acc, dt, speed, sections) -> np.ndarray:
    """IRI per section of ``wiener`` on the paper's quarter-car (no calibration)."""
    road = estimators.estimate("wiener", {"a1": acc}, dt, speed, vehicle.PAPER_CAR)
    return cal.section_iri(np.arange(acc.size) * dt * speed, road, sections)


def calibrate(method: str, car, prof, drives, ref):
    """One calibration: a float (the gain on ``wiener``'s IRI) for ``gain``, else
    ``(Calibration, IriCalibration or None)``."""
    nominal = nominal_for(car)
    if method == "gain":
        est = np.concatenate([uncalibrated_iri(a, dt, v, CAL_SECTIONS) for a, dt, v in drives])
        return cal.calibrate_iri_gain(est, np.tile(ref, len(drives)))
    if method == "profile":
        ds = [cal.drive(a, dt, speed=v) for a, dt, v in drives]
        return cal.calibrate(ds, prof, DX, nominal), None
    ds = [cal.drive(a, dt, speed=v) for a, dt, v in drives]
    table = np.column_stack([np.array(CAL_SECTIONS), ref])
    fit = cal.calibrate_iri(ds, [table] * len(ds), nominal, model=method)
    return fit.calibration, fit


def survey(car, calibration, seed: int, speeds=SURVEY_SPEEDS) -> dict:
    """Per survey speed (m/s), the absolute relative IRI error of every section (two roads
    each of classes B, C and D)."""
    rng = np.random.default_rng(seed)
    roads = [iso8608.taper(iso8608.profile(k, 500.0, DX, rng), DX, 5.0) for k in "BBCCDD"]
    out = {}
    for v in speeds:
        errs = []
        for prof in roads:
            acc, dt = record(car, prof, SURVEY_X0, v, SURVEY_LENGTH, rng)
            ref = true_iri(prof, SURVEY_X0, SURVEY_SECTIONS)
            if isinstance(calibration, float):
                est = calibration * uncalibrated_iri(acc, dt, v, SURVEY_SECTIONS)
            else:
                x, road = cal.estimate_profile(calibration, acc, dt, speed=v)
                est = cal.section_iri(x, road, SURVEY_SECTIONS)
            errs.append(np.abs(est / ref - 1.0))
        out[v] = np.concatenate(errs)
    return out


def measure(name: str, method: str, seed: int = 0, profiler_error_pct: float = 0.0,
            speeds=SURVEY_SPEEDS):  # fmt: skip
    """``(errors per survey speed, the IriCalibration or None, CPU s of the calibration)``."""
    car = CARS[name]
    prof, drives, ref = calibration_drives(car, seed, profiler_error_pct)
    t0 = time.process_time()
    got = calibrate(method, car, prof, drives, ref)
    elapsed = time.process_time() - t0
    c, fit = (got, None) if isinstance(got, float) else got
    return survey(car, c, seed + 1000, speeds), fit, elapsed


def _fit_lines(fit) -> list[str]:
    if fit is None:
        return []
    lines = []
    for p in fit.parameters:
        sd = "" if not np.isfinite(p.sd) else f" +- {p.sd:.3g} (prior {p.prior_sd:.3g})"
        lines.append(f"      {p.name} = {p.value:.4g}{sd} [{p.status}]")
    lines.append(
        f"      residual {fit.residual_pct:.1f} %, held-out sections {fit.held_out_pct:.1f} %"
        + (f", REFUSED: {fit.refused}" if fit.refused else "")
    )
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cars", default=",".join(CARS))
    p.add_argument("--methods", default=",".join(METHODS))
    p.add_argument("--profiler-error", type=float, default=0.0, help="per cent per section")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--speeds", default=",".join(f"{v:g}" for v in SURVEY_SPEEDS),
                   help="survey speeds, m/s")  # fmt: skip
    args = p.parse_args(argv)
    speeds = tuple(float(v) for v in args.speeds.split(","))
    print(f"profiler error {args.profiler_error:g} %; IRI per 100 m, mean / worst abs. error")
    print("car      method    " + "  ".join(f"{v:>4.0f} m/s    " for v in speeds))
    for name in args.cars.split(","):
        for method in args.methods.split(","):
            errs, fit, elapsed = measure(name, method, args.seed, args.profiler_error, speeds)
            cells = "  ".join(
                f"{100 * e.mean():5.1f} / {100 * e.max():5.1f}" for e in errs.values()
            )
            print(f"{name:8s} {method:8s}  {cells}   ({elapsed:.1f} CPU s)", flush=True)
            for line in _fit_lines(fit):
                print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
