"""The calibration judged outside its own model: drives simulated by tests/refsim.py (hand-written
equations integrated by solve_ivp, no roadest.halfcar), one departure from the calibration's
model at a time (experiments/independent_calibration.py: the car, the drives and the full
table in docs/real-car.md).

Per departure the car is calibrated from the default sedan on two drives at 12 and 18 m/s over a
class C reference road and surveys two other roads (classes C and D) at 10, 15 and 20 m/s: three
100 m sections per road, six per speed. The target: IRI per 100 m within 10 % mean and 20 %
worst at every speed. Each passing departure is also pinned at a few times its measured error
(the measured values beside); a departure that misses the target is a strict xfail with its
measured value in the reason.
"""

import pytest

from conftest import experiment

pytestmark = pytest.mark.heavy  # 27 CPU s (50 on a loaded machine): ten calibrations, surveys

ic = experiment("independent_calibration")

TARGET_MEAN, TARGET_WORST = 0.10, 0.20

PINNED = {
    "none": (0.04, 0.08),  # measured mean <= 1.8 %, worst <= 3.0 %
    "holder_rocks": (0.04, 0.12),  # measured mean <= 1.5 %, worst <= 5.0 %
    "tyre_damping": (0.04, 0.08),  # measured mean <= 1.6 %, worst <= 2.7 %
    "causal_logger": (0.04, 0.08),  # measured mean <= 1.7 %, worst <= 2.5 %
    "varying_speed": (0.04, 0.08),  # measured mean <= 1.6 %, worst <= 2.8 %
    "profiler_noise": (0.04, 0.06),  # measured mean <= 1.3 %, worst <= 2.4 %
    "gps_survey": (0.05, 0.08),  # measured mean <= 2.1 %, worst <= 3.4 %
}
"""(mean, worst) allowed per departure that meets the target, at every survey speed."""


@pytest.fixture(scope="module")
def run():
    """``ic.run``, shared by the module's tests so that pytest-xdist keeps them on one worker
    (tests/conftest.py): a car's drives are simulated once per process and shared by the
    departures that keep the car (seven of the ten keep the default one)."""
    return ic.run


@pytest.fixture(scope="module", params=list(PINNED))
def outcome(request, run):
    return run(request.param)


def _report(o):
    return ", ".join(
        f"{v:.0f} m/s {100 * o.mean(v):.1f} / {100 * o.worst(v):.1f} %" for v in ic.SURVEY_SPEEDS
    )


def test_the_target_holds_outside_the_model(outcome):
    o = outcome
    print(f"\n{o.departure}: IRI per 100 m mean / worst {_report(o)}; fit R^2 "
          f"{[round(r, 4) for r in o.calibration.r2]}, {o.cpu_s:.1f} CPU s")  # fmt: skip
    mean_ok, worst_ok = PINNED[o.departure]
    for v in ic.SURVEY_SPEEDS:
        assert o.mean(v) < TARGET_MEAN and o.worst(v) < TARGET_WORST, (o.departure, v)
        assert o.mean(v) < mean_ok and o.worst(v) < worst_ok, (o.departure, v)


MISSES = {
    "damper_1to3": "measured 40 to 56 % mean: the coherence drops below 0.9 under 5 to 7.5 Hz "
    "(the damper's rectified low frequencies), so the inversion keeps only 5 to 16 Hz and "
    "loses the body's band",
    "gps_calibration": "measured 57 to 63 % mean (fit R^2 0.02 / 0.43): with the distance "
    "from GPS speed (0.5 % scale error, 0.2 m/s noise) the calibration drives no longer "
    "register on the reference profile",
    "profiler_distance": "measured 45 to 51 % mean (fit R^2 0.59 / 0.78): a 0.2 % distance "
    "error on the reference profile is 0.9 m by the end of a 450 m drive, beyond the fit's "
    "0.5 m offset correction and with no scale to fit",
}
"""Departures that miss the target, with what was measured (experiments/independent_calibration.py)."""


@pytest.mark.parametrize(
    "departure",
    [pytest.param(d, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=r))
     for d, r in MISSES.items()],
)  # fmt: skip
def test_a_departure_that_misses_the_target(departure, run):
    o = run(departure)
    print(f"\n{departure}: IRI per 100 m mean / worst {_report(o)}")
    for v in ic.SURVEY_SPEEDS:
        assert o.mean(v) < TARGET_MEAN and o.worst(v) < TARGET_WORST, (departure, v)
