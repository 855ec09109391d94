"""What calibration from section IRIs costs where its input departs from the ideal: a gain alone
(on the uncalibrated quarter-car estimate), the profiler's own error in the sections'
IRI, and sections that are not the road driven (refused).

The drives are experiments/calibration_iri.py's (seed 0), as in tests/test_calibration_iri.py."""

import numpy as np
import pytest

from conftest import experiment
from roadest import calibration as cal

E = experiment("calibration_iri")


@pytest.mark.heavy
def test_the_gain_alone_misses_away_from_its_speeds():
    # One gain on the quarter-car estimate's IRI, fitted on the same two drives,
    # misses the target on the SUV at 10 m/s (measured 28.4 % mean, 36.8 % worst) and on the
    # van at 10 and 20 m/s (18.1 / 23.1 %, 25.9 / 36.2 %).
    errs, _, _ = E.measure("suv", "gain", seed=0)
    print({v: (round(100 * e.mean(), 1), round(100 * e.max(), 1)) for v, e in errs.items()})
    assert errs[10.0].mean() > 0.15


@pytest.mark.heavy
def test_iri_target_with_the_profilers_error():
    # The sections' reference IRI off by 3 % (one standard deviation) per section: measured
    # 4.4 / 9.3, 5.5 / 14.4, 6.1 / 13.6 % (without it 4.3 / 9.1, 5.5 / 14.6, 6.2 / 13.8 %).
    errs, fit, _ = E.measure("van", "speed", seed=0, profiler_error_pct=3.0)
    for v, e in errs.items():
        print(f"van, profiler error 3 %, {v:4.0f} m/s: mean {100 * e.mean():.1f} % worst "
              f"{100 * e.max():.1f} %")  # fmt: skip
    assert fit.refused == ""
    for v, e in errs.items():
        assert e.mean() < 0.10 and e.max() < 0.20, v


@pytest.mark.heavy
def test_sections_of_another_road_are_refused():
    # Reference IRIs that are not the road driven (each section's off by a factor of spread
    # 0.35 in its log, as sections of another road of mixed condition): the sections held out
    # are predicted badly, and the calibration says so. (Another homogeneous class C road is
    # not told apart: its sections' IRIs differ from these by about as little as the
    # estimate's own scatter, measured 5.8 % held out.)
    car = E.CARS["suv"]
    _, drives, ref = E.calibration_drives(car, seed=0)
    other = ref * np.exp(0.35 * np.random.default_rng(7).standard_normal(ref.size))
    ds = [cal.drive(a, dt, speed=v) for a, dt, v in drives]
    table = np.column_stack([np.array(E.CAL_SECTIONS), other])
    fit = cal.calibrate_iri(ds, [table] * 2, E.nominal_for(car))
    print(f"another road: held-out {fit.held_out_pct:.1f} %: {fit.refused}")
    assert "predicted" in fit.refused and fit.held_out_pct > cal.iri_fit.REFUSE_PCT


@pytest.mark.heavy
def test_one_speed_leaves_the_exponent_at_its_prior_and_three_check_the_middle():
    # One drive (12 m/s): the sections' IRIs cannot tell how the level moves with speed, so
    # the exponent is undetermined and held at 0 (a gain). Three drives (12, 15, 18 m/s): the
    # middle speed is predicted by the fit on the other two.
    car = E.CARS["suv"]
    prof, drives, ref = E.calibration_drives(car, seed=0)
    rng = np.random.default_rng(3)
    drives.insert(1, (*E.record(car, prof, E.CAL_X0, 15.0, E.CAL_LENGTH, rng), 15.0))
    ds = [cal.drive(a, dt, speed=v) for a, dt, v in drives]
    table = np.column_stack([np.array(E.CAL_SECTIONS), ref])
    one = cal.calibrate_iri(ds[:1], [table], E.nominal_for(car))
    status = {p.name: (p.status, p.value) for p in one.parameters}
    print(status)
    assert status["speed_exponent"] == ("held at prior (undetermined)", 0.0)
    assert status["gain"][0] == "fitted" and one.calibration.iri_speed_exponent == 0.0
    three = cal.calibrate_iri(ds, [table] * 3, E.nominal_for(car))
    print(three.speed_out_pct, three.held_out_pct)
    assert list(three.speed_out_pct) == [15.0] and three.refused == ""
    assert three.speed_out_pct[15.0] < 8.0  # measured 4.6 % (held-out sections 5.4 %)
