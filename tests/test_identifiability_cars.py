"""The profile calibration judged (roadest.calibration.calibrate_judged) on cars far from the
sedan, from the sedan with each car's wheelbase only: experiments/calibration_iri.py's small
car (the phone rigid 1.1 m ahead of the centre of gravity), van (1.2 m ahead on a 14 Hz
holder) and estate (rigid, 0.4 m behind), two 1 km drives at 12 and 18 m/s over a class C
profile, surveys of classes B to D at 10, 15 and 20 m/s scored against roadest.iri on the true
profile. The SUV is tests/test_identifiability.py's."""

import pytest

from conftest import experiment
from roadest import calibration as cal

E = experiment("calibration_iri")

pytestmark = pytest.mark.heavy  # each car: two drives simulated, a fit and two held-out fits

# measured (seed 0): each drive predicted by the fit on the other, R^2; the survey's worst
# mean and worst section |IRI error| per 100 m over 10, 15 and 20 m/s, %
MEASURED = {
    "small": ((0.9955, 0.9983), 1.6, 2.4),
    "van": ((0.9974, 0.9982), 1.3, 2.5),
    "estate": ((0.9983, 0.9994), 1.7, 2.6),
}


@pytest.mark.parametrize("name", list(MEASURED))
def test_a_car_far_from_the_sedan_is_calibrated_and_predicts(name):
    car = E.CARS[name]
    prof, drives, _ = E.calibration_drives(car, seed=0)
    ds = [cal.drive(a, dt, speed=v) for a, dt, v in drives]
    c, j = cal.calibrate_judged(ds, prof, E.DX, E.nominal_for(car))
    print(name, c.on_bound, j)
    assert j.refused == "" and min(j.predicted_r2) > 0.99
    assert j.held_at_prior == () and all(s < 0.05 for s in j.relative_sd.values())
    errs = E.survey(car, c, 1000)
    _, mean, worst = MEASURED[name]
    for v, e in errs.items():
        print(f"{name} {v:4.0f} m/s: mean {100 * e.mean():.1f} % worst {100 * e.max():.1f} %")
        assert e.mean() < 0.02 * mean + 0.01 and e.max() < 0.02 * worst + 0.02, v
