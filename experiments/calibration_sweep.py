"""Calibration on random half-cars: how often one calibration meets the survey target.

Each car is drawn at random within what passenger cars span (body 500 to 1100 kg per side,
wheelbase 2.4 to 3.1 m, centre of gravity 38 to 55 % of it behind the front axle, body
frequencies 1.0 to 1.8 Hz front and 1.1 to 2.0 Hz rear with damping ratios 0.2 to 0.45,
tyres 160 to 320 kN/m with 0 to 200 N s/m, wheels 28 to 60 kg, the phone anywhere from 30 %
of the wheelbase behind the centre of gravity to 0.3 m ahead of the front axle, on a holder of
6 to 25 Hz four times in five, else rigid). It is calibrated from the default car
(``halfcar.SEDAN`` with the car's wheelbase) on two 700 m drives at 12 and 18 m/s over a class
C road (100 Hz through the recorder's anti-alias filter, 0.02 m/s^2 noise), then surveys
classes B, C and D at 10, 15 and 20 m/s; the IRI per 100 m is scored against the true
profile's. The target: mean within 10 % and every section within 20 % at every speed.

``--true-held`` is an ORACLE: the calibration starts from the default car with the true car's
body mass, tyres and wheel masses, which the fit holds. It shows how much of what is left
comes from those held values.

Run: ``python experiments/calibration_sweep.py [--seed 0] [--cars 12] [--true-held]``.
"""

import argparse
import sys
import time

import numpy as np

from roadest import calibration as cal
from roadest import halfcar, iso8608, logger_model

DX, DT_SIM, RATE_HZ, NOISE, OFFSET = 0.05, 2e-3, 100.0, 0.02, 37.3
CAL_SPEEDS, SURVEY_SPEEDS = (12.0, 18.0), (10.0, 15.0, 20.0)
SECTIONS = [(50.0 + 100.0 * i, 150.0 + 100.0 * i) for i in range(4)]
HELD = ("m_body", "k_tyre_front", "k_tyre_rear", "m_wheel_front", "m_wheel_rear")


def random_car(rng) -> halfcar.HalfCar:
    """One side of a passenger car (module docstring's ranges)."""
    M, L = rng.uniform(500, 1100), rng.uniform(2.4, 3.1)
    a = rng.uniform(0.38, 0.55) * L
    b = L - a
    mf, mr = M * b / L, M * a / L
    kf = mf * (2 * np.pi * rng.uniform(1.0, 1.8)) ** 2
    kr = mr * (2 * np.pi * rng.uniform(1.1, 2.0)) ** 2
    kt = rng.uniform(160e3, 320e3)
    return halfcar.HalfCar(
        m_body=M, i_pitch=rng.uniform(0.7, 1.3) * M * a * b, a=a, b=b, k_front=kf,
        c_front=2 * rng.uniform(0.2, 0.45) * np.sqrt(kf * mf), k_rear=kr,
        c_rear=2 * rng.uniform(0.2, 0.45) * np.sqrt(kr * mr), k_tyre_front=kt,
        k_tyre_rear=kt * rng.uniform(0.9, 1.1), m_wheel_front=rng.uniform(30, 60),
        m_wheel_rear=rng.uniform(28, 55), c_tyre_front=rng.uniform(0, 200),
        c_tyre_rear=rng.uniform(0, 200), x_phone=rng.uniform(-0.3 * L, a + 0.3),
        holder_hz=rng.uniform(6, 25) if rng.random() < 0.8 else None,
        holder_zeta=rng.uniform(0.03, 0.3),
    )  # fmt: skip


def record(car, prof, x0, speed, length, rng):
    t = np.arange(int(length / speed / DT_SIM)) * DT_SIM
    res = halfcar.simulate(car, prof, DX, x0 + speed * t, DT_SIM)
    rec, dt = logger_model.record({"a1": res.phone}, DT_SIM, rate_hz=RATE_HZ)
    return rec["a1"] + NOISE * rng.standard_normal(rec["a1"].size), dt


def road(road_class, length, rng):
    return iso8608.taper(iso8608.profile(road_class, length, DX, rng), DX, 5.0)


def one_car(car, seed: int, true_held: bool) -> dict:
    rng = np.random.default_rng(seed)
    prof = road("C", 760.0, rng)
    drives = [cal.drive(*record(car, prof, OFFSET, v, 700.0, rng), speed=v) for v in CAL_SPEEDS]
    nominal = halfcar.SEDAN.replace(a=0.45 * car.wheelbase, b=0.55 * car.wheelbase)
    if true_held:
        nominal = nominal.replace(**{k: getattr(car, k) for k in HELD})
    t0 = time.perf_counter()
    c = cal.calibrate(drives, prof, DX, nominal)
    out = {"seconds": time.perf_counter() - t0, "r2": min(c.r2), "on_bound": c.on_bound}
    out["offset_error_m"] = max(abs(o - OFFSET) for o in c.offsets_m)
    for v in SURVEY_SPEEDS:
        errs = []
        for road_class in "BCD":
            prof = road(road_class, 500.0, rng)
            acc, dt = record(car, prof, 20.0, v, 460.0, rng)
            xt = np.arange(prof.size) * DX - 20.0
            ref = cal.section_iri(xt[xt >= 0], prof[xt >= 0], SECTIONS)
            x, est = cal.estimate_profile(c, acc, dt, speed=v)
            errs.append(np.abs(cal.section_iri(x, est, SECTIONS) / ref - 1.0))
        out[v] = np.concatenate(errs)
    out["met"] = all(out[v].mean() < 0.10 and out[v].max() < 0.20 for v in SURVEY_SPEEDS)
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cars", type=int, default=12)
    p.add_argument("--true-held", action="store_true", help="ORACLE: the true held values")
    args = p.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    met = sound = 0
    for i in range(args.cars):
        car = random_car(rng)
        r = one_car(car, 1000 * args.seed + i, args.true_held)
        met += r["met"]
        sound += not r["on_bound"]
        errs = " ".join(
            f"{v:.0f} m/s {100 * r[v].mean():.1f}/{100 * r[v].max():.1f}" for v in SURVEY_SPEEDS
        )
        print(
            f"car {i:2d}: phone {car.x_phone:+.2f} m from the CG, holder {car.holder_hz or 0:4.1f} Hz, "
            f"body {car.m_body:4.0f} kg | fit {r['seconds']:4.1f} s, R^2 {r['r2']:.4f}, offset "
            f"{r['offset_error_m']:.2f} m off, on bound {list(r['on_bound'])} | IRI % mean/max {errs}"
            f"{'' if r['met'] else '  MISSED'}",
            flush=True,
        )
    print(f"target met on {met} of {args.cars} cars; {sound} of {args.cars} fits on no bound")


if __name__ == "__main__":
    sys.exit(main())
