"""Calibration from a reference IRI per section (roadest.calibration.calibrate_iri and
``roadest calibrate --reference-iri``), and surveys with it.

The drives are experiments/calibration_iri.py's: half-cars other than the prior (an SUV with
the phone 0.3 m behind the centre of gravity on an 11 Hz holder, a small car and an estate
with the phone rigid ahead of and behind it, a van with it ahead on a 14 Hz holder),
simulated by halfcar.simulate through the 100 Hz logger with noise, calibrated at 12 and
18 m/s over 1 km of 100 m sections of known IRI, then surveying other roads of classes B to D
at 10, 15 and 20 m/s; the truth is roadest.iri on the true profile. The numbers in the
comments are experiments/calibration_iri.py's (seed 0)."""

import numpy as np
import pytest

from conftest import experiment
from roadest import calibration as cal
from roadest import halfcar, iso8608

E = experiment("calibration_iri")
LAT0, LON0, M_PER_DEG_LAT = 47.68, 17.63, 111_200.0


def _lon(x):
    """Longitude of a point ``x`` m east of (LAT0, LON0)."""
    return LON0 + np.asarray(x) / (M_PER_DEG_LAT * np.cos(np.radians(LAT0)))


def test_speed_gain_scales_each_block_by_its_closed_form():
    # At a constant speed v the speed-dependent gain multiplies the whole inverse by
    # iri_gain * (v / v_ref) ** beta; without an exponent the inverse is the plain one.
    rng = np.random.default_rng(3)
    prof = iso8608.taper(iso8608.profile("C", 300.0, E.DX, rng), E.DX, 5.0)
    acc, dt = E.record(halfcar.SEDAN, prof, 10.0, 15.0, 280.0, rng)
    plain = cal.iri_fit.to_calibration({}, halfcar.SEDAN, 12.0, (15.0,))
    _, base = cal.estimate_profile(plain, acc, dt, speed=15.0)
    scaled = cal.iri_fit.to_calibration({"gain": 1.3, "speed_exponent": 0.7}, halfcar.SEDAN,
                                        12.0, (15.0,))  # fmt: skip
    _, got = cal.estimate_profile(scaled, acc, dt, speed=15.0)
    want = base * 1.3 * (15.0 / 12.0) ** 0.7
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.max(np.abs(want)))
    assert plain.speed_gain(20.0) == 1.0 and scaled.speed_gain(12.0) == pytest.approx(1.3)


def test_section_iris_is_section_iri_within_runs():
    # Against roadest.calibration.section_iri (the golden car over the whole profile) where the
    # profile has no gap; a section reaching into a stop, or within the margin of a run's end,
    # is NaN.
    rng = np.random.default_rng(5)
    prof = iso8608.profile("C", 600.0, E.DX, rng)
    x = np.arange(prof.size) * E.DX
    secs = [(50.0, 150.0), (150.0, 250.0), (400.0, 500.0)]
    np.testing.assert_allclose(
        cal.section_iris(x, prof, secs), cal.section_iri(x, prof, secs), rtol=1e-12
    )
    gap = prof.copy()
    gap[(x > 300.0) & (x < 330.0)] = np.nan
    got = cal.section_iris(x, gap, secs + [(335.0, 345.0)])
    np.testing.assert_allclose(got[:2], cal.section_iri(x, prof, secs[:2]), rtol=1e-12)
    assert np.isfinite(got[2]) and np.isnan(got[3])  # 345 m is within 20 m of the gap's end


@pytest.fixture(scope="module")
def fits():
    """Per car, the speed model's calibration on its 12 and 18 m/s drives, and its survey."""
    out = {}
    for name in ("suv", "small", "estate", "van"):
        errs, fit, elapsed = E.measure(name, "speed", seed=0)
        out[name] = (errs, fit, elapsed)
    return out


# measured mean / worst abs. IRI error per 100 m (%) at 10, 15, 20 m/s (seed 0)
MEASURED = {
    "suv": ((3.2, 9.7), (3.7, 9.5), (3.9, 9.8)),
    "small": ((5.7, 10.3), (3.0, 9.2), (4.0, 12.0)),
    "estate": ((3.8, 10.6), (4.5, 10.3), (4.2, 11.0)),
    "van": ((4.3, 9.1), (5.5, 14.6), (6.2, 13.8)),
}


@pytest.mark.heavy
@pytest.mark.parametrize("name", list(MEASURED))
def test_iri_target_across_speeds(fits, name):
    # The target: IRI per 100 m within 10 % mean and 20 % worst at 10, 15 and 20 m/s, from
    # calibration drives at 12 and 18 m/s; the mean also within twice what was measured.
    errs, fit, elapsed = fits[name]
    for v, e in errs.items():
        print(f"{name} {v:4.0f} m/s: mean {100 * e.mean():.1f} % worst {100 * e.max():.1f} %")
    print(f"{name}: {[(p.name, round(p.value, 4), p.status) for p in fit.parameters]}, "
          f"held-out {fit.held_out_pct:.1f} %, {elapsed:.1f} CPU s")  # fmt: skip
    assert fit.refused == "" and fit.sections == 20
    assert [p.status for p in fit.parameters] == ["fitted", "fitted"]  # gain and exponent
    assert all(p.sd < 0.1 * p.prior_sd for p in fit.parameters)  # measured <= 0.066 of it
    for (v, e), (mean, _) in zip(errs.items(), MEASURED[name]):
        assert e.mean() < min(0.10, 0.02 * mean) and e.max() < 0.20, (name, v)


def test_bad_inputs_raise_one_clear_line():
    rng = np.random.default_rng(1)
    d = cal.drive(rng.standard_normal(4000), 0.01, speed=15.0)  # 600 m
    good = [[100.0, 200.0, 3.0]]
    with pytest.raises(ValueError, match="model must be one of speed, halfcar, both"):
        cal.calibrate_iri([d], [good], model="gain")
    with pytest.raises(ValueError, match=r"one table per drive \(1\), got 2"):
        cal.calibrate_iri([d], [good, good])
    with pytest.raises(ValueError, match="unknown HalfCar field"):
        cal.calibrate_iri([d], [good], held=("mass",))
    with pytest.raises(ValueError, match="start_m < end_m and iri_m_per_km > 0"):
        cal.calibrate_iri([d], [[[200.0, 100.0, 3.0]]])
    with pytest.raises(ValueError, match="lie inside the inverted runs"):
        cal.calibrate_iri([d], [[[590.0, 700.0, 3.0]]])  # beyond the drive's last 20 m
