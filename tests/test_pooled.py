"""experiments/real_pooled.py: the quarter car's closed-form response, and the pooled
likelihood's recovery of a car from a1 windows at three speeds.

The recordings are made here without the script's model: the road by
experiments/adaptive_study.py's spectral synthesis (the bent road of
experiments/real_identification.py: waviness 1.3 below 0.3 cycles/m, 5.6 above), the car by its
state-space equations held over each 1 ms step (scipy.signal.cont2discrete, sosfilt), 9.5 dB of white noise, then
scipy.signal.decimate to 100 Hz as a phone would log it.
"""

import functools
import warnings

import numpy as np
import pytest
from scipy import signal

from conftest import experiment
from roadest import vehicle

NOM = vehicle.PAPER_CAR


rp = experiment("real_pooled")


def _state_space(m1, k1, c1, m2=NOM.m2, k2=NOM.k2):
    """States (x1, x2, x1', x2'), input the road r, output the body acceleration x1''."""
    A = np.array([
        [0, 0, 1, 0],
        [0, 0, 0, 1],
        [-k1 / m1, k1 / m1, -c1 / m1, c1 / m1],
        [k1 / m2, -(k1 + k2) / m2, c1 / m2, -c1 / m2],
    ])  # fmt: skip
    B = np.array([[0.0], [0.0], [0.0], [k2 / m2]])
    return A, B, A[2:3], np.zeros((1, 1))


def test_body_response_matches_state_space():
    f = np.geomspace(0.1, 50, 40)
    m1, k1, c1 = 300.0, 45000.0, 2500.0
    with warnings.catch_warnings():  # its conversion to a ratio of polynomials (D = 0)
        warnings.simplefilter("ignore", signal.BadCoefficients)
        _, h = signal.freqresp(_state_space(m1, k1, c1), 2 * np.pi * f)
    got = rp.body_response(f, m1, k1, c1, NOM.m2, NOM.k2)
    assert np.max(np.abs(got / h - 1)) < 1e-9  # measured 6e-12


def _windows(car, speeds, per_speed, seconds, seed):
    """a1 at 100 Hz of ``car`` (m1, k1, c1) on a new stretch of the bent road per window."""
    bench = experiment("adaptive_study")
    psd = experiment("real_identification").bent_psd()
    rng = np.random.default_rng(seed)
    dt, n = 1e-3, int(round((seconds + 3) / 1e-3))
    sos = signal.zpk2sos(*signal.ss2zpk(*signal.cont2discrete(_state_space(*car), dt)[:4]))
    rows, vs = [], []
    for v in speeds:
        a1 = signal.sosfilt(sos, bench._spectral(n, v * dt, psd, rng, True, per_speed), axis=-1)
        a1 = signal.decimate(bench._noise(a1, 9.5, rng), 10, axis=-1)
        rows += list(a1[:, 300:])  # 3 s of start dropped
        vs += [v] * per_speed
    return rows, vs


STARTS = ((0.5, 1.2, 0.3), (1.7, 1.2, 0.3))
"""Two starting cars (m1 / nominal, Hz, damping ratio) instead of the script's grid of 18: on
16 seeds of each case the fit ended where the full grid's did (measured m1 difference 0)."""


@functools.cache
def _pooled_fit(factors, speeds, seed):
    """The car ``factors`` times the nominal's (m1, k1, c1), and the pooled fit of two 30 s
    windows of it at each of ``speeds``: made once per process (seed 3 at 10, 15 and 20 m/s
    is both tests' below)."""
    car = [getattr(NOM, k) * x for k, x in zip(("m1", "k1", "c1"), factors)]
    with warnings.catch_warnings():  # ss2zpk's numerator has leading zeros (D = 0)
        warnings.simplefilter("ignore", signal.BadCoefficients)
        rows, vs = _windows(car, speeds, 2, 30.0, seed=seed)
    return car, rp.fit_windows(rows, 0.01, vs, smooth=1.0, starts=STARTS)


@pytest.mark.parametrize("factors", [(1.0, 1.0, 1.0), (1.4, 1.4, 1.4)])
def test_pooled_speeds_recover_the_car(factors):
    """Two 30 s windows at each of 10, 15, 20 m/s; the second car has the nominal's body
    frequency and damping ratio, only m1 (against the fixed m2, k2) differs. Measured over
    seeds 0 to 15 (nominal car; 1.4 times): m1 rms error 10 and 13 % (max 21 and 28 %), body
    frequency 3.4 and 3.2 % (max 6.8 %), damping ratio 5.3 and 5.5 % (max 14 %)."""
    car, got = _pooled_fit(factors, (10.0, 15.0, 20.0), 3)
    fb = np.sqrt(car[1] / car[0]) / (2 * np.pi)
    zeta = car[2] / (2 * np.sqrt(car[1] * car[0]))
    assert not got["on bound"]
    assert abs(got["m1"] / car[0] - 1) < 0.4  # 3 times the rms error (seed 3: 6.6, 4.7 %)
    assert abs(got["f_body_hz"] / fb - 1) < 0.12
    assert abs(got["zeta"] / zeta - 1) < 0.2


@pytest.mark.heavy
@pytest.mark.parametrize("factors", [(1.0, 1.0, 1.0), (1.4, 1.4, 1.4)])
def test_speeds_tell_the_car_from_the_road_where_one_speed_does_not(factors):
    """The same likelihood over six windows at one speed (15 m/s) against two at each of 10,
    15 and 20 m/s, over 8 seeds: at one speed the road's shape absorbs the car (its twin,
    docs/adaptive.md). Measured m1 rms error, pooled against one speed: 11.5 against 45.8 %
    (nominal car), 14.1 against 33.5 % (1.4 times)."""
    rms = {}
    for speeds in ((10.0, 15.0, 20.0), (15.0, 15.0, 15.0)):
        err = []
        for seed in range(8):
            car, got = _pooled_fit(factors, speeds, seed)
            err.append(got["m1"] / car[0] - 1)
        rms[speeds[0]] = np.sqrt(np.mean(np.square(err)))
    assert rms[10.0] < 0.25  # measured 0.115 and 0.141
    assert rms[10.0] < 0.6 * rms[15.0]  # measured ratio 0.25 and 0.42
