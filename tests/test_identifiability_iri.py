"""What a reference IRI per section determines of a half-car: the SUV of
tests/test_identifiability.py calibrated on its sections' IRI at 12 and 18 m/s with the
half-car's parameters free (roadest.calibration.calibrate_iri, model ``"halfcar"``) from the
sedan with the body mass and axle distances given; the parameters the IRIs leave undetermined
are held at the prior and reported so, the given ones held as given."""

import math

import numpy as np
import pytest

from conftest import experiment
from roadest import calibration as cal

E = experiment("calibration_iri")
SUV = E.CARS["suv"]

# the half-car model's fit and its two held-out refits: about a minute of CPU
pytestmark = [pytest.mark.heavy, pytest.mark.slow]


def test_section_iris_determine_a_few_parameters_and_hold_the_rest():
    _, drives, ref = E.calibration_drives(SUV, seed=0)
    ds = [cal.drive(a, dt, speed=v) for a, dt, v in drives]
    table = np.column_stack([np.array(E.CAL_SECTIONS), ref])
    given = ("m_body", "a", "b")
    nominal = E.nominal_for(SUV).replace(m_body=900.0, a=1.3, b=1.5)
    got = cal.calibrate_iri(ds, [table] * 2, nominal, model="halfcar", held=given)
    status = {p.name: p.status for p in got.parameters}
    for p in got.parameters:
        print(f"{p.name} = {p.value:.4g} +- {p.sd:.3g} (prior {p.prior_sd:.3g}) [{p.status}]")
    print(f"residual {got.residual_pct:.1f} %, held out {got.held_out_pct:.1f} %")
    assert got.refused == ""
    assert {n for n, s in status.items() if s == "held (given)"} == set(given)
    assert (got.calibration.car.m_body, got.calibration.car.a, got.calibration.car.b) == (
        900.0, 1.3, 1.5,
    )  # fmt: skip
    fitted = {n for n, s in status.items() if s in ("fitted", "on bound")}
    held = {n for n, s in status.items() if s == "held at prior (undetermined)"}
    assert "gain" in fitted and len(fitted) <= 3  # two speeds' IRIs: a few numbers
    assert held and all(math.isnan(p.sd) for p in got.parameters if p.name in held)
    for p in got.parameters:
        if p.name in held:
            assert p.value == p.prior
            assert getattr(got.calibration.car, "x_phone" if p.name == "phone_ahead_of_mid"
                           else p.name) == pytest.approx(p.value if p.name != "phone_ahead_of_mid"
                           else nominal.x_phone)  # fmt: skip
        elif p.name in fitted:
            assert p.sd < 0.5 * p.prior_sd
    # measured: gain 0.658, phone_ahead_of_mid 0.31 m (prior 1.04, true -0.2), holder_hz
    # 12.3 Hz (true 11) fitted, the rest held; residual 2.8 %, held out 3.5 %; surveys
    # 3.0 / 7.9, 2.9 / 8.1, 2.0 / 7.2 % (mean / worst at 10, 15, 20 m/s)
    errs = E.survey(SUV, got.calibration, 1000)
    for v, e in errs.items():
        print(f"SUV halfcar model {v:4.0f} m/s: mean {100 * e.mean():.1f} % worst {100 * e.max():.1f} %")  # fmt: skip
        assert e.mean() < 0.07 and e.max() < 0.20, v
