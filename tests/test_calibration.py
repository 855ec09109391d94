"""Calibration of a car with a phone on a reference road, and surveys with it.

The recordings are made by the half-car (simulated at 500 Hz, through the 100 Hz logger of
roadest.logger_model with its anti-alias filter, plus 0.02 m/s^2 white noise) with parameters
that differ from the nominal car the calibration starts from (masses, tyres and wheel masses
too, which the calibration keeps nominal), so the fit never sees its own model's data. The
truth the surveys are scored against is roadest.iri on the true profile."""

import ast
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.fft
import scipy.optimize
import scipy.signal

from roadest import calibration as cal
from roadest import estimators, halfcar, iso8608, logger_model, vehicle
from roadest import spectral as _spectral
from roadest.calibration import fit as cal_fit

pytestmark = pytest.mark.heavy  # the module's fixtures simulate and fit the drives

DX = 0.05
DT_SIM = 2e-3
RATE_HZ = 100.0
NOISE = 0.02  # m/s^2
OFFSET = 37.3  # front axle's position on the reference profile at the first sample, m
CAL_SPEEDS = (12.0, 18.0)
SURVEY_SPEEDS = (10.0, 15.0, 20.0)
SECTIONS = [(50.0 + 100.0 * i, 150.0 + 100.0 * i) for i in range(4)]  # 400 m, margins 50 m

# A sedan other than the default: stiffer front, softer rear, CG further forward, heavier body
# and front wheels, a stiffer tyre, the phone further back on a stiffer, better damped holder.
SEDAN_TRUE = halfcar.SEDAN.replace(
    m_body=800.0, i_pitch=1000.0, a=1.1, b=1.6, k_front=30e3, c_front=2300.0, k_rear=22e3,
    c_rear=1500.0, k_tyre_front=230e3, m_wheel_front=45.0, x_phone=0.7, holder_hz=15.0,
    holder_zeta=0.15,
)  # fmt: skip
# A quite different car: one side of a mid-size SUV (heavier, longer, stiffer), the phone on
# a soft vent holder at 9 Hz with little damping, tyres with some damping.
SUV_TRUE = halfcar.HalfCar(
    m_body=1000.0, i_pitch=2300.0, a=1.35, b=1.55, k_front=42e3, c_front=3200.0,
    k_rear=46e3, c_rear=3000.0, k_tyre_front=280e3, k_tyre_rear=280e3, m_wheel_front=55.0,
    m_wheel_rear=50.0, c_tyre_front=100.0, c_tyre_rear=100.0, x_phone=1.0, holder_hz=9.0,
    holder_zeta=0.06,
)  # fmt: skip

# A loaded estate car, stiff, with the phone on a holder on the centre console behind the
# centre of gravity: its response is mostly the rear axle's, so the alignment with the nominal
# car (phone ahead of the centre of gravity) takes the rear wheel for the front one.
ESTATE_TRUE = halfcar.HalfCar(
    m_body=1040.0, i_pitch=1340.0, a=1.29, b=1.40, k_front=50e3, c_front=4200.0, k_rear=73e3,
    c_rear=5100.0, k_tyre_front=265e3, k_tyre_rear=280e3, m_wheel_front=36.0,
    m_wheel_rear=50.0, c_tyre_front=12.0, c_tyre_rear=165.0, x_phone=-0.41, holder_hz=13.0,
    holder_zeta=0.12,
)  # fmt: skip


REAL_CAR_DOC = Path(__file__).resolve().parents[1] / "docs" / "real-car.md"


def _doc_row(row: str) -> list[tuple[float, float]]:
    """The (mean, worst) % at 10, 15 and 20 m/s of ``row`` (its first column up to `` (``) in
    docs/real-car.md's "Measured" table."""
    lines = REAL_CAR_DOC.read_text().splitlines()
    start = lines.index("| car | 10 m/s | 15 m/s | 20 m/s |")
    for ln in lines[start + 2 :]:
        cells = [c.strip().strip("*") for c in ln.strip("|").split("|")]
        if cells[0].split(" (")[0] == row:
            return [tuple(float(v) for v in c.split(" / ")) for c in cells[1:]]
    raise AssertionError(f"no row {row!r} in docs/real-car.md's Measured table")


def _assert_doc_row(row: str, measured) -> None:
    """The docs quote what the test measures, to their rounding (0.05 points)."""
    for (qm, qw), (m, w), v in zip(_doc_row(row), measured, SURVEY_SPEEDS):
        assert abs(100 * m - qm) <= 0.06 and abs(100 * w - qw) <= 0.06, (row, v, 100 * m, 100 * w)


def _record(car, prof, x0, speed, length, rng):
    t = np.arange(int(length / speed / DT_SIM)) * DT_SIM
    res = halfcar.simulate(car, prof, DX, x0 + speed * t, DT_SIM)
    rec, dt = logger_model.record({"a1": res.phone}, DT_SIM, rate_hz=RATE_HZ)
    return rec["a1"] + NOISE * rng.standard_normal(rec["a1"].size), dt


def _reference_road():
    prof = iso8608.profile("C", 760.0, DX, np.random.default_rng(2024))
    return iso8608.taper(prof, DX, 5.0)


def _calibration_drives(car, seed):
    prof, rng = _reference_road(), np.random.default_rng(seed)
    return prof, [
        cal.drive(*_record(car, prof, OFFSET, v, 700.0, rng), speed=v) for v in CAL_SPEEDS
    ]


def _nominal_for(car):
    """What a user knows before calibrating: the default car with the measured wheelbase."""
    return halfcar.SEDAN.replace(a=0.45 * car.wheelbase, b=0.55 * car.wheelbase)


@pytest.fixture(scope="module")
def sedan_calibration():
    prof, drives = _calibration_drives(SEDAN_TRUE, seed=1)
    t0 = time.process_time()
    c = cal.calibrate(drives, prof, DX, _nominal_for(SEDAN_TRUE))
    elapsed = time.process_time() - t0
    print(f"\ncalibration on two 700 m drives: {elapsed:.1f} CPU s (target < 10 s)")
    return c, elapsed, prof, drives


@pytest.fixture(scope="module")
def sedan_survey_drives():
    return _survey_drives(SEDAN_TRUE, seed=11)


@pytest.fixture(scope="module")
def sedan_survey(sedan_calibration, sedan_survey_drives):
    return _survey_errors(sedan_calibration[0], sedan_survey_drives)


def _survey_drives(car, seed):
    """Survey drives over classes B, C and D (new seeds), per survey speed: ``(accel, dt,
    true IRI per 100 m section, IRI per section of wiener on the paper's car)``."""
    rng = np.random.default_rng(seed)
    out = {}
    for v in SURVEY_SPEEDS:
        out[v] = []
        for road_class in "BCD":
            prof = iso8608.taper(iso8608.profile(road_class, 500.0, DX, rng), DX, 5.0)
            x0 = 20.0
            acc, dt = _record(car, prof, x0, v, 460.0, rng)
            xt = np.arange(prof.size) * DX - x0
            ref = cal.section_iri(xt[xt >= 0], prof[xt >= 0], SECTIONS)
            road_u = estimators.estimate("wiener", {"a1": acc}, dt, v, vehicle.PAPER_CAR)
            xu = np.arange(acc.size) * dt * v
            out[v].append((acc, dt, ref, cal.section_iri(xu, road_u, SECTIONS)))
    return out


def _survey_errors(c, drives):
    """Relative IRI errors per 100 m section, calibrated and uncalibrated, per survey speed,
    of the drives of :func:`_survey_drives`."""
    out = {}
    for v, runs in drives.items():
        errs, uncal = [], []
        for acc, dt, ref, est_u in runs:
            x, est = cal.estimate_profile(c, acc, dt, speed=v)
            errs.append(cal.section_iri(x, est, SECTIONS) / ref - 1.0)
            uncal.append(est_u / ref - 1.0)
        out[v] = (np.abs(np.concatenate(errs)), np.abs(np.concatenate(uncal)))
    return out


def _assert_survey_target(label, c, car, seed, allowed=(0.10, 0.20)):
    """The target at every survey speed: IRI per 100 m within 10 % mean, 20 % worst (or the
    tighter ``allowed`` (mean, worst), a few times what was measured); returns the errors."""
    out = _survey_errors(c, _survey_drives(car, seed=seed))
    for v, (e, u) in out.items():
        print(f"{label} {v:4.0f} m/s: calibrated mean {100 * e.mean():.1f} % max "
              f"{100 * e.max():.1f} % | uncalibrated mean {100 * u.mean():.1f} % max "
              f"{100 * u.max():.1f} %")  # fmt: skip
        assert e.mean() < 0.10 and e.max() < 0.20, (label, v)
        assert e.mean() < allowed[0] and e.max() < allowed[1], (label, v)
    return out


def test_calibration_recovers_known_parameters():
    # Masses, tyres and wheel masses as the nominal car's (the set the fit keeps fixed): the
    # fitted parameters must be the true ones.
    nominal = _nominal_for(SEDAN_TRUE)
    true = SEDAN_TRUE.replace(m_body=nominal.m_body, k_tyre_front=nominal.k_tyre_front,
                              m_wheel_front=nominal.m_wheel_front)  # fmt: skip
    prof, drives = _calibration_drives(true, seed=3)
    c = cal.calibrate(drives, prof, DX, nominal)
    for name in cal.FIT_FIELDS:
        got, want = getattr(c.car, name), getattr(true, name)
        assert got == pytest.approx(want, rel=0.03), name  # measured <= 0.6 % (k_rear)
    assert c.gain == pytest.approx(1.0, abs=0.01)  # measured 3e-3
    assert np.allclose(c.offsets_m, OFFSET, atol=0.01)  # measured 1e-4 m
    assert min(c.r2) > 0.999 and c.on_bound == ()  # measured 0.9999
    assert all(lo <= 0.6 and hi >= 15.0 for lo, hi in c.trusted_hz)  # measured 0.5 to 20 Hz


def test_alignment_finds_a_known_offset(sedan_calibration):
    _, _, prof, drives = sedan_calibration
    for d in drives:
        exact, corr = cal.align(SEDAN_TRUE, prof, DX, d)
        assert exact == pytest.approx(OFFSET, abs=0.01) and corr > 0.95  # measured 3e-3 m, 0.99
        nominal, _ = cal.align(_nominal_for(SEDAN_TRUE), prof, DX, d)
        assert nominal == pytest.approx(OFFSET, abs=0.5)  # measured 0.13, 0.21 m: the model's phase
    # a recording searched for on another road finds no good match
    other = iso8608.taper(iso8608.profile("C", 760.0, DX, np.random.default_rng(99)), DX, 5.0)
    assert cal.align(SEDAN_TRUE, other, DX, drives[0])[1] < 0.3  # measured 0.08


def test_iri_target_other_roads_and_speeds(sedan_calibration, sedan_survey):
    c, elapsed, _, _ = sedan_calibration
    assert c.on_bound == () and min(c.r2) > 0.99  # measured 0.9999
    assert elapsed < 10.0  # CPU s, the target; measured 2.8 s (26 s wall at a load of 20)
    for v, (e, u) in sedan_survey.items():
        print(f"sedan {v:4.0f} m/s: calibrated mean {100 * e.mean():.1f} % max "
              f"{100 * e.max():.1f} % | uncalibrated wiener(PAPER_CAR) mean "
              f"{100 * u.mean():.1f} % max {100 * u.max():.1f} %")  # fmt: skip
        assert e.mean() < 0.10 and e.max() < 0.20, v  # the target
        assert e.mean() < 0.04 and e.max() < 0.07, v  # measured mean <= 1.7 %, max <= 2.8 %
    # docs/real-car.md's Measured table quotes these (12 sections per speed: 3 roads x 4)
    _assert_doc_row("sedan, calibrated", [(e.mean(), e.max()) for e, _ in sedan_survey.values()])
    _assert_doc_row("sedan, uncalibrated", [(u.mean(), u.max()) for _, u in sedan_survey.values()])


def test_iri_target_holds_for_an_suv():
    prof, drives = _calibration_drives(SUV_TRUE, seed=5)
    c = cal.calibrate(drives, prof, DX, _nominal_for(SUV_TRUE))
    print(f"\nSUV fit: R^2 {np.round(c.r2, 4)}, on bound {c.on_bound}")
    assert c.on_bound == () and min(c.r2) > 0.99
    out = _assert_survey_target("SUV", c, SUV_TRUE, seed=12, allowed=(0.04, 0.07))
    # measured mean <= 1.2 %, max <= 2.1 %; the docs' Measured table quotes them
    _assert_doc_row("SUV, calibrated", [(e.mean(), e.max()) for e, _ in out.values()])
    _assert_doc_row("SUV, uncalibrated", [(u.mean(), u.max()) for _, u in out.values()])


def test_calibration_finds_the_front_wheel_when_the_rear_axle_dominates():
    prof, drives = _calibration_drives(ESTATE_TRUE, seed=5)
    nominal = _nominal_for(ESTATE_TRUE)
    for d in drives:  # the alignment alone is one wheelbase short
        off = cal.align(nominal, prof, DX, d)[0]
        print(f"\nestate: aligned at {off - OFFSET:+.2f} m from the truth")
        assert off - OFFSET == pytest.approx(-ESTATE_TRUE.wheelbase, abs=0.5)
    c = cal.calibrate(drives, prof, DX, nominal)
    print(f"estate fit: R^2 {np.round(c.r2, 4)}, offsets {np.round(c.offsets_m, 3)}, "
          f"on bound {c.on_bound}")  # fmt: skip
    assert np.allclose(c.offsets_m, OFFSET, atol=0.1) and c.on_bound == ()  # measured 0.02 m
    assert min(c.r2) > 0.99  # measured 0.995; 0.88 and the gain on its bound from the alignment
    _assert_survey_target("estate", c, ESTATE_TRUE, seed=13, allowed=(0.08, 0.10))  # <= 3.8 / 4.6 %


def test_a_phone_without_a_holder_is_fitted_on_a_rigid_mount():
    # A phone lying on the floor behind the centre of gravity; the nominal car has a holder,
    # whose fit ends at 40 Hz and a damping ratio of 1 (both bounds, R^2 0.9974).
    car = SEDAN_TRUE.replace(holder_hz=None, x_phone=-0.3)
    prof, drives = _calibration_drives(car, seed=7)
    c = cal.calibrate(drives, prof, DX, _nominal_for(car))
    assert c.car.holder_hz is None and c.on_bound == ()
    assert min(c.r2) > 0.999  # measured 0.9992
    _assert_survey_target("floor", c, car, seed=14, allowed=(0.05, 0.08))  # <= 1.8 / 2.9 %


def test_iri_gain_from_reference_sections(sedan_calibration, sedan_survey, sedan_survey_drives):
    # A reference IRI per section only: one gain on the uncalibrated IRI, fitted at 15 m/s on
    # the reference road, then applied on other roads at 10, 15 and 20 m/s (the survey drives
    # of the physical calibration's test, wiener's IRI per section on them made there).
    _, _, prof, _ = sedan_calibration
    rng = np.random.default_rng(21)
    v_ref = 15.0
    acc, dt = _record(SEDAN_TRUE, prof, OFFSET, v_ref, 700.0, rng)
    sections = [(50.0 + 100.0 * i, 150.0 + 100.0 * i) for i in range(6)]
    xt = np.arange(prof.size) * DX - OFFSET
    ref = cal.section_iri(xt[xt >= 0], prof[xt >= 0], sections)
    road_u = estimators.estimate("wiener", {"a1": acc}, dt, v_ref, vehicle.PAPER_CAR)
    est = cal.section_iri(np.arange(acc.size) * dt * v_ref, road_u, sections)
    g = cal.calibrate_iri_gain(est, ref)
    assert g == pytest.approx(np.linalg.lstsq(est[:, None], ref, rcond=None)[0][0], rel=1e-12)
    physical = sedan_survey
    worst_gain, gained = {}, []
    for v in SURVEY_SPEEDS:
        before, after = [], []
        for _, _, r, e in sedan_survey_drives[v]:
            before.append(e / r - 1.0)
            after.append(g * e / r - 1.0)
        b, a_ = np.abs(np.concatenate(before)), np.abs(np.concatenate(after))
        worst_gain[v] = a_.max()
        gained.append((a_.mean(), a_.max()))
        print(f"IRI gain {g:.3f} (fitted at {v_ref:.0f} m/s) at {v:4.0f} m/s: mean "
              f"{100 * b.mean():.1f} -> {100 * a_.mean():.1f} %, max {100 * b.max():.1f} -> "
              f"{100 * a_.max():.1f} % (physical calibration: max "
              f"{100 * physical[v][0].max():.1f} %)")  # fmt: skip
        if v == v_ref:  # at its own speed the gain removes most of the bias
            assert a_.mean() < 0.5 * b.mean()  # measured 19.3 -> 2.5 %
    # away from its speed a gain does not carry over as the physical model does
    worst_physical = max(e.max() for e, _ in physical.values())
    assert max(worst_gain.values()) > 2 * worst_physical  # measured 45 % against 2.8 %
    _assert_doc_row("sedan, IRI gain fitted at 15 m/s", gained)


def test_calibration_yaml_round_trip(tmp_path, sedan_calibration):
    c = sedan_calibration[0]
    path = tmp_path / "car.yaml"
    c.to_yaml(str(path))
    back = cal.Calibration.from_yaml(str(path))
    assert back == c
    assert [p.name for p in tmp_path.iterdir()] == ["car.yaml"]  # no temporary file left
    with pytest.raises(ValueError, match="a calibration needs the keys"):
        cal.Calibration.from_dict({"car": c.car.as_dict()})


def test_bad_inputs_raise_one_clear_line(sedan_calibration):
    c = sedan_calibration[0]
    a = np.zeros(1000)
    with pytest.raises(ValueError, match="exactly one of speed"):
        cal.drive(a, 0.01, speed=10.0, distance=np.arange(1000.0))
    with pytest.raises(ValueError, match="non-decreasing"):
        cal.drive(a, 0.01, distance=-np.arange(1000.0))
    with pytest.raises(ValueError, match=r"the speed must be >= 2 m/s over at least 64"):
        cal.estimate_profile(c, a, 0.01, speed=1.5)
    nan = np.arange(1000.0) * 0.15
    nan[500] = np.nan
    with pytest.raises(ValueError, match="distance contains 1 NaN"):
        cal.estimate_profile(c, a, 0.01, distance=nan)
    with pytest.raises(ValueError, match="accel contains 1 NaN"):
        cal.estimate_profile(c, np.where(np.arange(1000) == 7, np.nan, a), 0.01, speed=15.0)
    with pytest.raises(ValueError, match="one IRI per section"):
        cal.calibrate_iri_gain([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="longer than the profile"):
        cal.align(halfcar.SEDAN, np.zeros(100), DX, cal.drive(a, 0.01, speed=10.0))


def test_notches_are_not_blown_up():
    # Phone at the centre of gravity of a symmetric car on a rigid mount: the heave it records
    # is notched at f = v (2 k + 1) / (2 L). The inverse must not blow up there.
    car = halfcar.SEDAN.replace(a=1.35, b=1.35, k_rear=halfcar.SEDAN.k_front,
                                c_rear=halfcar.SEDAN.c_front, m_wheel_rear=40.0,
                                x_phone=0.0, holder_hz=None)  # fmt: skip
    c = cal.Calibration(car=car, gain=1.0, offsets_m=(), speeds=(), r2=(), band_hz=(0.5, 20.0),
                        trusted_hz=())  # fmt: skip
    rng, v = np.random.default_rng(4), 15.0
    prof = iso8608.taper(iso8608.profile("C", 400.0, DX, rng), DX, 5.0)
    acc, dt = _record(car, prof, 10.0, v, 380.0, rng)
    x, est = cal.estimate_profile(c, acc, dt, speed=v)
    true = np.interp(x + 10.0, np.arange(prof.size) * DX, prof)
    n, p_true = iso8608.psd(true, DX)
    _, p_est = iso8608.psd(est, DX)
    notch = np.abs(n - 1.0 / (2 * car.wheelbase)) < 0.01  # cycles/m around the first notch
    ratio = p_est[notch] / p_true[notch]
    # measured 0.85 to 1.9 (without a noise term, i.e. an exact inverse: 0.9 to 17). The
    # estimated noise PSD is 2x the true one; what is left at the notch is the finite run's
    # leakage into it, which a Wiener gain with a white noise term does not model.
    assert np.all(ratio < 3.0), ratio


# ----------------------------------------------------------------------------- any speed

SWING_LENGTH = 460.0  # m driven; the reported sections are SECTIONS (50 to 450 m)


def _swing_distance(t):
    """Distance of a car whose speed swings 15 + 5 sin(2 pi t / 20) m/s (10 to 20), m."""
    return 15.0 * t - 5.0 * 20.0 / (2 * np.pi) * (np.cos(2 * np.pi * t / 20.0) - 1.0)


def _record_along(car, prof, x0, distance_fn, length, rng):
    """A 100 Hz recording along any speed profile: (accel, dt, distance of each sample)."""
    t = np.arange(int(3 * length / 10.0 / DT_SIM)) * DT_SIM  # room for 10 m/s on average
    d = distance_fn(t)
    d = d[: np.searchsorted(d, length)]
    res = halfcar.simulate(car, prof, DX, x0 + d, DT_SIM)
    rec, dt = logger_model.record({"a1": res.phone}, DT_SIM, rate_hz=RATE_HZ)
    acc = rec["a1"] + NOISE * rng.standard_normal(rec["a1"].size)
    return acc, dt, d[:: int(round(dt / DT_SIM))][: acc.size]


def _halved(acc, d):
    """The same drive at 50 Hz: pairs of samples averaged (accel and distance)."""
    n = acc.size // 2 * 2
    return acc[:n].reshape(-1, 2).mean(axis=1), d[:n].reshape(-1, 2).mean(axis=1)


@pytest.fixture(scope="module")
def swing_drives():
    """Drives at 10 to 20 m/s over classes B, C and D (new seeds): (prof, acc, dt, d, ref)."""
    rng, out = np.random.default_rng(31), []
    for road_class in "BCD":
        prof = iso8608.taper(iso8608.profile(road_class, 500.0, DX, rng), DX, 5.0)
        acc, dt, d = _record_along(SEDAN_TRUE, prof, 20.0, _swing_distance, SWING_LENGTH, rng)
        xt = np.arange(prof.size) * DX - 20.0
        out.append((prof, acc, dt, d, cal.section_iri(xt[xt >= 0], prof[xt >= 0], SECTIONS)))
    return out


def test_iri_target_with_a_varying_speed(sedan_calibration, swing_drives):
    c = sedan_calibration[0]
    errs = []
    for _, acc, dt, d, ref in swing_drives:
        assert np.ptp(np.gradient(d, dt)) > 9.0  # the speed does swing by 10 m/s
        x, est = cal.estimate_profile(c, acc, dt, distance=d)
        errs.append(cal.section_iri(x, est, SECTIONS) / ref - 1.0)
    e = np.abs(np.concatenate(errs))
    print(
        f"\nspeed 10 to 20 m/s: IRI per 100 m mean {100 * e.mean():.1f} % max {100 * e.max():.1f} %"
    )
    assert e.mean() < 0.10 and e.max() < 0.20  # the target
    assert e.mean() < 0.04 and e.max() < 0.06  # measured mean 1.2 %, max 1.9 %


def test_blocks_beat_one_speed_on_a_varying_speed(sedan_calibration, swing_drives, monkeypatch):
    # Profile error in 0.1 to 1 cycles/m against the truth filtered the same way: blocks at
    # their own speeds against the whole drive inverted at its mean speed (one interval).
    c = sedan_calibration[0]
    sos = scipy.signal.butter(4, (0.1, 1.0), btype="band", output="sos", fs=1.0 / DX)

    def rms_error():
        out = []
        for prof, acc, dt, d, _ in swing_drives:
            x, est = cal.estimate_profile(c, acc, dt, distance=d)
            true = np.interp(x + 20.0, np.arange(prof.size) * DX, prof)
            sel = (x > 50.0) & (x < 410.0)
            e, t = scipy.signal.sosfiltfilt(sos, est)[sel], scipy.signal.sosfiltfilt(sos, true)[sel]
            out.append(np.sqrt(np.mean((e - t) ** 2) / np.mean(t**2)))
        return np.array(out)

    blocks = rms_error()
    monkeypatch.setattr(cal_fit, "BLOCK_SPREAD", np.inf)
    one = rms_error()
    print(f"\nprofile error 0.1-1 cycles/m: blocks {np.round(100 * blocks, 1)} %, one speed "
          f"{np.round(100 * one, 1)} %")  # fmt: skip
    assert np.all(blocks < 0.7 * one)  # measured 3.5-4.5 % against 7.0-9.7 %


def test_rate_halving_leaves_iri_unchanged(sedan_calibration, swing_drives):
    c = sedan_calibration[0]
    diffs = []
    for _, acc, dt, d, _ in swing_drives:
        x, est = cal.estimate_profile(c, acc, dt, distance=d)
        a2, d2 = _halved(acc, d)
        x2, est2 = cal.estimate_profile(c, a2, 2 * dt, distance=d2 - d2[0])
        i100 = cal.section_iri(x, est, SECTIONS)
        diffs.append(cal.section_iri(x2 + d2[0], est2, SECTIONS) / i100 - 1.0)
    h = np.abs(np.concatenate(diffs))
    print(
        f"\n100 Hz against pairs averaged to 50 Hz: IRI per 100 m mean {100 * h.mean():.1f}, max {100 * h.max():.1f} %"
    )
    assert h.max() < 0.05  # measured mean 2.5 %, max 3.5 %


def _one_speed_wiener(c, acc, dt, v):
    """The one-speed inverse as it was before the blocks: the whole run, noise floor from 50 to
    95 % of Nyquist, no band limit (m, at each time sample)."""
    xe, nfft = _spectral.extend(acc[None, :], "reflect")
    f = _spectral.frequencies(nfft, dt)
    X, P = _spectral.periodogram(xe, dt, nfft)
    H = c.gain * halfcar.frequency_response(c.car, f, v)["phone"]
    noise = _spectral.noise_floor(P, f, dt)
    S = _spectral.road_level(P, f, np.abs(H) ** 2, noise, v)[:, None] * _spectral.road_shape(f, v)
    w = np.conj(H) * S / (np.abs(H) ** 2 * S + noise[:, None])
    w[:, 0] = 0.0
    return scipy.fft.irfft(w * X, n=nfft, axis=-1)[0, : acc.size]


def test_constant_speed_is_the_one_speed_inverse(sedan_calibration):
    c = sedan_calibration[0]
    rng, v = np.random.default_rng(41), 15.0
    prof = iso8608.taper(iso8608.profile("C", 500.0, DX, rng), DX, 5.0)
    acc, dt = _record(SEDAN_TRUE, prof, 20.0, v, 460.0, rng)
    assert cal_fit._knots(np.full(acc.size, v), dt, cal_fit.BLOCK_SPREAD, cal_fit.BLOCK_MIN_S) == [
        0, acc.size - 1
    ]  # one interval: both blocks are the whole run  # fmt: skip
    x, est = cal.estimate_profile(c, acc, dt, speed=v)
    x_d, est_d = cal.estimate_profile(c, acc, dt, distance=v * dt * np.arange(acc.size))
    np.testing.assert_allclose(est_d, est, rtol=0, atol=1e-9 * np.max(np.abs(est)))
    old = _one_speed_wiener(c, acc, dt, v)
    xo = np.arange(acc.size) * dt * v
    diff = cal.section_iri(x, est, SECTIONS) / cal.section_iri(xo, old, SECTIONS) - 1.0
    xt = np.arange(prof.size) * DX - 20.0
    ref = cal.section_iri(xt[xt >= 0], prof[xt >= 0], SECTIONS)
    print(f"\nconstant 15 m/s: IRI against the one-speed inverse {np.round(100 * diff, 2)} %, "
          f"against the truth {np.round(100 * (cal.section_iri(x, est, SECTIONS) / ref - 1), 2)} %")  # fmt: skip
    assert np.max(np.abs(diff)) < 0.03  # measured 0.95 to 1.35 % (the band limit, the noise fit)


def test_estimate_on_a_2_km_varying_drive_is_fast(sedan_calibration):
    c, rng = sedan_calibration[0], np.random.default_rng(43)
    prof = iso8608.taper(iso8608.profile("C", 2060.0, DX, rng), DX, 5.0)
    acc, dt, d = _record_along(SEDAN_TRUE, prof, 20.0, _swing_distance, 2000.0, rng)
    t0 = time.perf_counter()
    x, est = cal.estimate_profile(c, acc, dt, distance=d)
    elapsed = time.perf_counter() - t0
    print(
        f"\nestimate_profile on a 2 km drive at 10 to 20 m/s ({acc.size} samples): {elapsed:.2f} s"
    )
    assert np.all(np.isfinite(est)) and x[-1] > 1999.0
    assert elapsed < 5.0  # target a few seconds; measured 0.95 s (13130 samples)


@pytest.mark.parametrize("car", [SEDAN_TRUE, SUV_TRUE, ESTATE_TRUE.replace(holder_hz=None)])
def test_phone_response_in_closed_form_is_the_linear_solve(car):
    # halfcar.phone_axle_responses (Cramer's rule on heave and pitch, the holder on top)
    # against axle_responses' solve of the whole mass-spring-damper system, tyre damping and
    # a rigid mount included, one car and several at once.
    f = np.linspace(0.0, 60.0, 1201)
    ref = halfcar.axle_responses(car, f)["phone"]
    one = halfcar.phone_axle_responses(car, f)
    assert np.max(np.abs(one - ref)) < 1e-12 * np.max(np.abs(ref))  # measured 8e-16
    other = car.replace(k_front=1.3 * car.k_front, a=0.9 * car.a, b=car.b + 0.1 * car.a)
    fields = {k: np.array([getattr(car, k), getattr(other, k)]) for k in halfcar.UNITS}
    if car.holder_hz is None:
        fields["holder_hz"] = None
    many = halfcar.phone_axle_responses_many(fields, f)
    ref2 = halfcar.axle_responses(other, f)["phone"]
    assert np.max(np.abs(many[0] - ref)) < 1e-12 * np.max(np.abs(ref))
    assert np.max(np.abs(many[1] - ref2)) < 1e-12 * np.max(np.abs(ref2))


@pytest.mark.parametrize("zeta", [0.15, 1.0, 1.5])
def test_simulate_matches_dlsim(zeta):
    # halfcar.simulate runs the discrete system mode by mode: against scipy's own bilinear
    # transform and dlsim, for an underdamped holder, a critically damped one (a defective
    # mode: simulate falls back to dlsim) and an overdamped one (real modes), tyre damping
    # included (the road's velocity an input).
    car = SUV_TRUE.replace(holder_zeta=zeta)
    prof = _reference_road()[:2400]
    d = 3.0 + 15.0 * DT_SIM * np.arange(3000)
    res = halfcar.simulate(car, prof, DX, d, DT_SIM)
    u = np.stack([res.road_front, res.road_rear], axis=-1)
    u = np.hstack([u, np.gradient(u, DT_SIM, axis=0)])
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete(
        halfcar.state_space(car, road_velocity=True), DT_SIM, method="bilinear"
    )
    x0 = np.linalg.solve(np.eye(Ad.shape[0]) - Ad, Bd @ np.r_[u[0, :2], 0.0, 0.0])
    _, y, _ = scipy.signal.dlsim((Ad, Bd, Cd, Dd, DT_SIM), u, x0=x0)
    for i, name in enumerate(halfcar.OUTPUTS):
        ref = y[:, i]
        assert np.max(np.abs(getattr(res, name) - ref)) < 1e-9 * np.max(np.abs(ref)), name


def test_fit_jacobian_is_scipys_forward_difference():
    # The fit's batched Jacobian against scipy's own 2-point finite differences of the same
    # residual, at the nominal start and next to a bound (where the step turns back).
    prof, drives = _calibration_drives(SEDAN_TRUE, 7)
    nominal = _nominal_for(SEDAN_TRUE)
    names = cal_fit._fit_names(nominal)
    lims = cal_fit.bounds(nominal)
    preds = [
        cal_fit._Predictor(d, prof, DX, OFFSET, nominal.wheelbase, cal.BAND_HZ) for d in drives
    ]
    x0 = np.array(cal_fit._start(nominal, names) + [0.0, 0.0])
    scales = np.r_[np.maximum(np.abs(x0[: len(names) - 1]), 0.1), 1.0, 0.1, 0.1]
    lo = np.array([lims[n][0] for n in names] + [-0.5, -0.5]) / scales
    hi = np.array([lims[n][1] for n in names] + [0.5, 0.5]) / scales

    def residual(p):
        car, gain, shifts = cal_fit._unpack(p, names, scales, nominal)
        return np.concatenate([q.residual(car, gain, s) for q, s in zip(preds, shifts)])

    for p in (x0 / scales, np.where(np.arange(x0.size) == 0, hi[0] - 1e-12, x0 / scales)):
        ref = scipy.optimize._numdiff.approx_derivative(
            residual, p, method="2-point", bounds=(lo, hi)
        )
        jac = cal_fit._jacobian(preds, p, (lo, hi), names, scales, nominal)
        assert np.max(np.abs(jac - ref)) < 1e-6 * np.max(np.abs(ref))


def test_calibration_imports_no_estimator():
    # The calibration package sits below the estimators (estimators/calibrated.py imports it):
    # none of its files imports roadest.estimators, roadest.study, roadest.cli or
    # roadest.drive (read from their syntax trees), and importing it loads none of them.
    higher = ("roadest.estimators", "roadest.study", "roadest.cli", "roadest.drive")
    for path in sorted(Path(cal.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                parts = ["roadest", "calibration"][: 3 - node.level] if node.level else []
                mod = ".".join(parts + ([node.module] if node.module else []))
                names = [mod] + [f"{mod}.{a.name}" for a in node.names]
            else:
                continue
            assert not [n for n in names if n.startswith(higher)], (path.name, names)
    code = (
        "import json, sys, roadest.calibration; "
        "print(json.dumps([m for m in sys.modules if m.startswith('roadest')]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = json.loads(out.stdout)
    assert "roadest.calibration.fit" in loaded and "roadest.spectral" in loaded
    assert not [m for m in loaded if m.startswith(higher)], loaded


@pytest.mark.parametrize("cond", ["paper", "phone_floor"])
def test_reference_drives_together_are_the_drives_one_by_one(cond):
    # reference_drives.drives_many (the quarter-cars simulated in one call) gives each sample the
    # numbers reference_drives.drives gives it alone, bit for bit.
    from roadest import config
    from roadest.study import conditions, halfcars, jobs, reference_drives, settings, simulation

    cfg = config.load([])
    rjob = jobs.ResponsesJob.of(settings.responses_settings(cfg, "C", cond, "mkc", 60, 54, 0))
    rec = dict(jobs.NoisyJob.of(settings.noisy_settings(cfg, "C", cond, "mkc", 60, 54, 9.5, 0)).recorder)  # fmt: skip
    samples = np.arange(5)
    half = conditions.is_half_car(rjob.car)
    cars = (halfcars.sample_half_cars(rjob, samples) if half
            else simulation.true_cars(rjob, samples)[0])  # fmt: skip
    profs = [reference_drives.road(rjob.seed, int(i), rjob.dx_m) for i in samples]
    args = (rjob.dx_m, rjob.speed, rjob.dt, rec, 9.5, rjob.seed)
    many = reference_drives.drives_many(cars, profs, *args, samples)
    for j, i in enumerate(samples):
        car = cars[j] if half else cars.take(slice(j, j + 1))
        one = reference_drives.drives(car, profs[j], *args, int(i))
        assert len(one) == len(many[j]) == len(reference_drives.SPEED_FACTORS)
        for (a, dt, v), (b, dt2, v2) in zip(one, many[j]):
            assert np.array_equal(a, b) and dt == dt2 and v == v2
