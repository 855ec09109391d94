"""Calibration judged outside its own model: drives simulated by tests/refsim.py.

The car (``refsim.Car()``: one side of a sedan other than the default, the phone 0.7 m ahead of
the centre of gravity on a 15 Hz holder) is simulated by the reference simulator, which shares
no code with roadest.halfcar, and calibrated as a user would (``roadest.calibration.calibrate``
from ``halfcar.SEDAN`` with the measured wheelbase) on two drives at 12 and 18 m/s over a class
C reference road (100 Hz, 0.02 m/s^2 noise); it then surveys other roads (classes C and D) at
10, 15 and 20 m/s, the IRI per 100 m scored against the true profile's. One departure from the
calibration's model at a time (:data:`DEPARTURES`), and all of them together. Target: IRI per
100 m within 10 % mean, 20 % worst at every speed.

Run: ``python experiments/independent_calibration.py [--seed 0] [departure ...]``; prints a
markdown table (docs/real-car.md, "Judged outside its own model").
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import refsim  # noqa: E402  (tests/refsim.py: the reference simulator)

from roadest import calibration as cal  # noqa: E402
from roadest import halfcar, iso8608  # noqa: E402

DX, FS, RATE_HZ, NOISE, OFFSET = 0.05, 1000.0, 100.0, 0.02, 37.3
CAL_SPEEDS, SURVEY_SPEEDS = (12.0, 18.0), (10.0, 15.0, 20.0)
CAL_LENGTH, SURVEY_LENGTH, SURVEY_X0 = 450.0, 360.0, 20.0
SECTIONS = [(30.0 + 100.0 * i, 130.0 + 100.0 * i) for i in range(3)]
SURVEY_CLASSES = "CD"
SWING = 0.25  # the calibration drives' speed swings by +-25 % ...
SWING_PERIOD_S = 12.0  # ... over this period
ROCKING = {"lever": 0.06, "sensor_offset": 0.03, "rock_hz": 8.0, "rock_zeta": 0.08}
"""A phone cantilevered 6 cm ahead of its clamp, the accelerometer 3 cm further, rocking at
8 Hz (a vent or suction-cup arm's rotation)."""

DEPARTURES = {
    "none": {},
    "holder_rocks": {"car": ROCKING},
    "tyre_damping": {"car": {"c_tyre_front": 700.0, "c_tyre_rear": 700.0}},
    "damper_1to3": {"car": {"rebound_ratio": 3.0}},
    "causal_logger": {"causal": True},
    "varying_speed": {"swing": True},
    "gps_survey": {"gps": ("survey",)},
    "gps_calibration": {"gps": ("reference", "survey")},
    "profiler_noise": {"profiler": {"noise_m": 0.4e-3, "scale": 0.0}},
    "profiler_distance": {"profiler": {"noise_m": 0.0, "scale": 0.002}},
    "damper_1to1.5": {"car": {"rebound_ratio": 1.5}},
    "damper_1to2": {"car": {"rebound_ratio": 2.0}},
    "gps_calibration_good": {
        "gps": ("reference", "survey"),
        "gps_error": {"scale": 0.0, "speed_noise": 0.05},
    },
    "profiler_distance_0.05": {"profiler": {"noise_m": 0.0, "scale": 0.0005}},
}
DEPARTURES["all"] = {
    "car": {**ROCKING, "c_tyre_front": 700.0, "c_tyre_rear": 700.0, "rebound_ratio": 3.0},
    "causal": True, "swing": True, "gps": ("reference", "survey"),
    "profiler": {"noise_m": 0.4e-3, "scale": 0.002},
}  # fmt: skip
"""What each departure changes (``car``: :class:`refsim.Car` fields; ``causal``: the logger's
anti-alias filter causal, not zero-phase; ``swing``: the calibration drives' speed swings;
``gps``: the drives (survey, or calibration and survey) whose distance comes from GPS speed
(:data:`GPS`, or ``gps_error``); ``profiler``: the reference profile measured with elevation noise (m) and a
distance meter's relative error)."""
GPS = {"scale": 0.005, "speed_noise": 0.2}
"""A phone's GPS speed: 0.5 % scale error and 0.2 m/s of white noise at 1 Hz fixes."""


@dataclasses.dataclass(frozen=True)
class Outcome:
    """One departure's calibration and survey: ``errors[v]`` the absolute relative IRI errors
    per 100 m section at survey speed ``v`` (m/s)."""

    departure: str
    calibration: cal.Calibration
    errors: dict
    cpu_s: float

    def mean(self, v: float) -> float:
        return float(self.errors[v].mean())

    def worst(self, v: float) -> float:
        return float(self.errors[v].max())


@functools.cache
def _road(kind: str, seed: int, k: int) -> np.ndarray:
    if kind == "reference":
        prof = iso8608.profile("C", CAL_LENGTH + OFFSET + 40.0, DX, np.random.default_rng(seed))
    else:
        rng = np.random.default_rng([seed, 7, k])
        prof = iso8608.profile(SURVEY_CLASSES[k], SURVEY_LENGTH + 40.0, DX, rng)
    return iso8608.taper(prof, DX, 5.0)


@functools.cache
def _drive(car: refsim.Car, kind: str, seed: int, k: int, v: float, swing: bool):
    """The phone at 1 kHz over one road: (t, accel, x)."""
    prof = _road(kind, seed, k)
    x0, length = (OFFSET, CAL_LENGTH) if kind == "reference" else (SURVEY_X0, SURVEY_LENGTH)
    motion = (
        refsim.swinging_speed(x0, v, SWING * v, SWING_PERIOD_S)
        if swing
        else refsim.constant_speed(x0, v)
    )
    return refsim.simulate(car, prof, DX, motion, length / v, rate_hz=FS)


def _recorded(car, kind, seed, k, v, dep, rng):
    """The 100 Hz recording and its distance (m from the first sample)."""
    t, acc, x = _drive(car, kind, seed, k, v, bool(dep.get("swing")) and kind == "reference")
    rec = refsim.log(acc, FS, RATE_HZ, causal=bool(dep.get("causal")))
    rec = rec + NOISE * rng.standard_normal(rec.size)
    step = int(round(FS / RATE_HZ))
    tr, xr = t[::step], x[::step]
    gps = dep.get("gps_error", GPS)
    d = refsim.gps_distance(tr, xr, rng, **gps) if kind in dep.get("gps", ()) else xr - xr[0]
    return rec, 1.0 / RATE_HZ, d


def nominal_for(car: refsim.Car) -> halfcar.HalfCar:
    """What a user knows before calibrating: the default car with the measured wheelbase."""
    return halfcar.SEDAN.replace(a=0.45 * car.wheelbase, b=0.55 * car.wheelbase)


def run(departure: str, seed: int = 0) -> Outcome:
    """Calibrate under one departure (:data:`DEPARTURES`) and survey (module docstring)."""
    dep = DEPARTURES[departure]
    car = refsim.Car().replace(**dep.get("car", {}))
    rng = np.random.default_rng([seed, 1])
    t0 = time.process_time()
    drives = [
        cal.drive(a, dt, distance=d)
        for a, dt, d in (_recorded(car, "reference", seed, 0, v, dep, rng) for v in CAL_SPEEDS)
    ]
    ref = _road("reference", seed, 0)
    if dep.get("profiler"):
        ref = refsim.profiler(ref, DX, np.random.default_rng([seed, 2]), **dep["profiler"])
    c = cal.calibrate(drives, ref, DX, nominal_for(car))
    errors = {}
    for v in SURVEY_SPEEDS:
        out = []
        for k in range(len(SURVEY_CLASSES)):
            prof = _road("survey", seed, k)
            a, dt, d = _recorded(car, "survey", seed, k, v, dep, rng)
            x, est = cal.estimate_profile(c, a, dt, distance=d)
            xt = np.arange(prof.size) * DX - SURVEY_X0
            truth = cal.section_iri(xt[xt >= 0], prof[xt >= 0], SECTIONS)
            out.append(cal.section_iri(x, est, SECTIONS) / truth - 1.0)
        errors[v] = np.abs(np.concatenate(out))
    return Outcome(departure, c, errors, time.process_time() - t0)


def table(outcomes) -> str:
    """A markdown table: per departure, mean / worst IRI error at each survey speed, and the
    fit's R^2 and parameters on a bound."""
    head = " | ".join(f"{v:.0f} m/s mean / worst" for v in SURVEY_SPEEDS)
    lines = [
        f"| departure | {head} | fit R^2 | on bound |",
        "|---" * (len(SURVEY_SPEEDS) + 3) + "|",
    ]
    for o in outcomes:
        cells = " | ".join(
            f"{100 * o.mean(v):.1f} / {100 * o.worst(v):.1f} %" for v in SURVEY_SPEEDS
        )
        r2 = ", ".join(f"{r:.3f}" for r in o.calibration.r2)
        bound = ", ".join(o.calibration.on_bound) or "-"
        lines.append(f"| {o.departure} | {cells} | {r2} | {bound} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("departures", nargs="*", default=list(DEPARTURES))
    args = p.parse_args(argv)
    outcomes = []
    for name in args.departures:
        outcomes.append(run(name, args.seed))
        print(f"{name}: {outcomes[-1].cpu_s:.1f} CPU s", file=sys.stderr)
    print(table(outcomes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
