"""Calibration judged by what the drives determine and what it predicts, on a car far from the
sedan: an SUV (body 900 kg, axles 1.30 / 1.50 m from the centre of gravity, the phone 0.3 m
behind it on an 11 Hz holder; experiments/calibration_iri.py's ``suv``), two drives at 12 and
18 m/s over a known class C profile (roadest.calibration.calibrate_judged), and the same car
calibrated on the sections' IRI with the half-car's parameters free
(roadest.calibration.calibrate_iri, model ``"halfcar"``). Surveys are scored on other roads of
classes B to D at 10, 15 and 20 m/s against roadest.iri on the true profile."""

import numpy as np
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


def test_the_command_holds_and_lists_the_given_fields(suv, tmp_path, capsys):
    # roadest calibrate --reference with the body mass and axle distances in --car: they are
    # held as given (b = 1.5 m in the file written, listed as given, not as kept nominal) and
    # the centre of gravity is not fitted.
    import pandas as pd
    import yaml

    from roadest import cli

    prof, drives, _ = suv
    ref = tmp_path / "reference.csv"
    x = np.arange(prof.size) * E.DX
    pd.DataFrame({"distance_m": x, "elevation_m": prof}).to_csv(ref, index=False)
    recs = []
    for d in drives:
        path = tmp_path / f"cal{d.speed:.0f}.csv"
        t = np.arange(d.accel.size) * d.dt
        pd.DataFrame({"time": t, "a1": d.accel, "speed": d.speed}).to_csv(path, index=False)
        recs.append(str(path))
    car = tmp_path / "car.yaml"
    car.write_text("m_body: 900\na: 1.3\nb: 1.5\n")
    out = tmp_path / "suv.yaml"
    status = cli.main(["calibrate", *recs, "--reference", str(ref), "--car", str(car),
                       "--out", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    print(text)
    assert status == 0
    lines = {ln.split(":")[0].strip(): ln for ln in text.splitlines() if ":" in ln}
    assert "m_body = 900 kg, a = 1.3 m, b = 1.5 m" in lines[f"held as given ({car})"]
    assert " a = " not in lines["fitted"] and " b = " not in lines["kept nominal"]
    assert "m_body" not in lines["kept nominal"]
    data = yaml.safe_load(out.read_text())["car"]
    assert (data["m_body"], data["a"], data["b"]) == (900.0, 1.3, 1.5)
