"""Calibration judged by what the drives determine and what it predicts, on a car far from the
sedan: an SUV (body 900 kg, axles 1.30 / 1.50 m from the centre of gravity, the phone 0.3 m
behind it on an 11 Hz holder; experiments/calibration_iri.py's ``suv``), two drives at 12 and
18 m/s over a known class C profile (roadest.calibration.calibrate_judged), and the same car
calibrated on the sections' IRI with the half-car's parameters free
(roadest.calibration.calibrate_iri, model ``"halfcar"``). Surveys are scored on other roads of
classes B to D at 10, 15 and 20 m/s against roadest.iri on the true profile."""

import pytest

from conftest import experiment
from roadest import calibration as cal
from roadest.calibration import fit

E = experiment("calibration_iri")
SUV = E.CARS["suv"]

pytestmark = pytest.mark.heavy  # each test fits the half-car to two 1 km drives


@pytest.fixture(scope="module")
def suv():
    prof, drives, ref = E.calibration_drives(SUV, seed=0)
    return prof, [cal.drive(a, dt, speed=v) for a, dt, v in drives], ref


def _survey(c):
    errs = E.survey(SUV, c, 1000)
    for v, e in errs.items():
        print(f"SUV {v:4.0f} m/s: mean {100 * e.mean():.1f} % worst {100 * e.max():.1f} %")
    return errs


def test_a_fit_that_does_not_predict_its_other_drive_is_refused(suv):
    # From the sedan with the SUV's wheelbase only, the fit ends on no bound but reproduces
    # the drives with R^2 0.79 and 0.58 (surveying 66 to 124 % off in the mean): each drive
    # predicted by the fit on the other gives R^2 0.29 and -0.04, and the calibration is
    # refused with that reason.
    prof, drives, _ = suv
    c, j = cal.calibrate_judged(drives, prof, E.DX, E.nominal_for(SUV))
    print(c.r2, c.on_bound, j.predicted_r2, j.refused)
    assert min(j.predicted_r2) < fit.PREDICT_R2_MIN and "predicted by the fit on the other" in j.refused  # fmt: skip


def test_a_bound_the_drives_determine_is_no_failure(suv):
    # The body mass given (held): the pitch inertia ends on its upper bound, yet the drives
    # determine it (relative sd 1e-2) and each drive is predicted by the fit on the other with
    # R^2 0.998; the calibration is kept and surveys within 2.6 / 4.2, 1.6 / 2.9, 2.2 / 3.0 %
    # (mean / worst at 10, 15, 20 m/s).
    prof, drives, _ = suv
    nominal = E.nominal_for(SUV).replace(m_body=900.0)
    c, j = cal.calibrate_judged(drives, prof, E.DX, nominal, held=("m_body",))
    print(c.on_bound, j)
    assert c.car.m_body == 900.0 and "i_pitch" in c.on_bound and j.held_at_prior == ()
    assert j.relative_sd["i_pitch"] < fit.UNDETERMINED_SD and j.refused == ""
    assert min(j.predicted_r2) > 0.99
    for v, e in _survey(c).items():
        assert e.mean() < 0.06 and e.max() < 0.12, v


def test_an_undetermined_parameter_on_a_bound_is_held_at_its_prior(suv, monkeypatch):
    # The threshold lowered below every uncertainty, so that every parameter on a bound counts
    # as undetermined: the pitch inertia is then held at the prior's (the sedan's 1215 kg m^2)
    # and the rest fitted again, and the calibration is judged by its prediction as before.
    prof, drives, _ = suv
    monkeypatch.setattr(fit, "UNDETERMINED_SD", 0.0)
    nominal = E.nominal_for(SUV).replace(m_body=900.0)
    c, j = cal.calibrate_judged(drives, prof, E.DX, nominal, held=("m_body",))
    print(c.on_bound, j)
    assert j.held_at_prior == ("i_pitch",) and c.car.i_pitch == nominal.i_pitch
    assert "i_pitch" not in j.relative_sd
