"""The reference simulator of tests/refsim.py: on the linear case it is scipy's lsim of the
half-car's state space, and each departure it adds changes what the phone records."""

import numpy as np
import pytest
import scipy.signal
from refsim import Car, constant_speed, gps_distance, log, profiler, simulate

from roadest import halfcar, iso8608

DX = 0.05


def _road(length=200.0, seed=1):
    return iso8608.taper(iso8608.profile("C", length, DX, np.random.default_rng(seed)), DX, 5.0)


@pytest.mark.parametrize("c_tyre, allowed", [(0.0, 0.008), (700.0, 0.025)])
def test_the_linear_case_is_lsim_of_the_state_space(c_tyre, allowed):
    # A symmetric damper, the holder's rocking decoupled (no lever, the sensor at the phone's
    # centre of mass) and a phone so light it does not load the body: the car of
    # halfcar.state_space, run by scipy.signal.lsim on the same road (its heights and, with
    # tyre damping, its velocities at 2 kHz) from the same equilibrium.
    car = Car(phone_mass=1e-4, phone_inertia=1e-7, c_tyre_front=c_tyre, c_tyre_rear=c_tyre)
    hc = halfcar.HalfCar(
        m_body=car.m_body, i_pitch=car.i_pitch, a=car.a, b=car.b, k_front=car.k_front,
        c_front=car.c_front, k_rear=car.k_rear, c_rear=car.c_rear,
        k_tyre_front=car.k_tyre_front, k_tyre_rear=car.k_tyre_rear,
        m_wheel_front=car.m_wheel_front, m_wheel_rear=car.m_wheel_rear, c_tyre_front=c_tyre,
        c_tyre_rear=c_tyre, x_phone=car.x_clamp, holder_hz=car.holder_hz,
        holder_zeta=car.holder_zeta,
    )  # fmt: skip
    prof, v = _road(), 15.0
    t, acc, x = simulate(car, prof, DX, constant_speed(20.0, v), 8.0, rate_hz=2000.0)
    grid = np.arange(prof.size) * DX
    behind = [x, x - car.wheelbase]
    u = np.stack([np.interp(s, grid, prof) for s in behind], axis=-1)
    if c_tyre:
        slope = np.diff(prof) / DX
        u = np.hstack([u, v * np.stack([np.interp(s, grid[:-1] + DX / 2, slope) for s in behind], -1)])  # fmt: skip
    A, B, C, D = halfcar.state_space(hc, road_velocity=bool(c_tyre))
    x0 = -np.linalg.solve(A, B @ np.where(np.arange(u.shape[1]) < 2, u[0], 0.0))
    _, y, _ = scipy.signal.lsim((A, B, C, D), u, t, X0=x0)
    ref = y[:, halfcar.OUTPUTS.index("phone")]
    err = np.sqrt(np.mean((acc - ref) ** 2)) / np.std(ref)
    print(f"\nrefsim against lsim, tyre damping {c_tyre:.0f} N s/m: RMS {100 * err:.2f} %")
    # measured 0.24 % and 0.82 % (solve_ivp's rtol 1e-4 at the road's kinks; 1e-3 % and 0.09 %
    # at rtol 1e-7, what is left being lsim's linear interpolation of the road's velocity)
    assert err < allowed


@pytest.fixture(scope="module")
def baseline():
    prof = _road()
    t, acc, x = simulate(Car(), prof, DX, constant_speed(20.0, 15.0), 8.0)
    return prof, t, acc, x


def _rel(a, ref):
    return np.sqrt(np.mean((a - ref) ** 2)) / np.std(ref)


@pytest.mark.parametrize(
    "change, low, high",
    [
        ({"lever": 0.06, "sensor_offset": 0.03}, 1.0, 2.0),  # measured 139 %
        ({"c_tyre_front": 700.0, "c_tyre_rear": 700.0}, 0.2, 0.4),  # measured 29 %
        ({"rebound_ratio": 3.0}, 0.1, 0.25),  # measured 16 %
        ({"rock_hz": 5.0}, 0.0, 0.01),  # decoupled without a lever: measured 0.3 %
    ],
)
def test_each_car_departure_changes_the_recording(baseline, change, low, high):
    prof, _, acc, _ = baseline
    _, other, _ = simulate(Car().replace(**change), prof, DX, constant_speed(20.0, 15.0), 8.0)
    d = _rel(other, acc)
    print(f"\n{change}: the phone's acceleration moves by {100 * d:.1f} % of its RMS")
    assert low <= d < high


def test_the_loggers_gps_and_profiler_depart_as_told(baseline):
    prof, t, acc, x = baseline
    zero, causal = log(acc, 1000.0, 100.0, causal=False), log(acc, 1000.0, 100.0, causal=True)
    assert zero.size == causal.size == acc.size // 10
    assert _rel(causal, zero) > 0.3  # the causal filter's phase: measured 75 %
    # the causal filter's delay is its group delay at low frequencies (a Butterworth of order
    # 4 at 40 Hz: scipy.signal.group_delay), read from the lag of the cross-correlation
    w, gd = scipy.signal.group_delay(scipy.signal.butter(4, 40.0, fs=1000.0), w=[1.0], fs=1000.0)
    fine = scipy.signal.sosfilt(scipy.signal.butter(4, 40.0, fs=1000.0, output="sos"), acc)
    lags = np.arange(-30, 31)
    xc = [np.dot(fine[50 + k : acc.size - 50 + k], acc[50 : acc.size - 50]) for k in lags]
    assert lags[int(np.argmax(xc))] == pytest.approx(gd[0], abs=2.0)  # samples at 1 kHz
    rng = np.random.default_rng(0)
    d = gps_distance(t, x, rng, scale=0.01, speed_noise=0.2)
    assert np.all(np.diff(d) >= 0) and d[0] == 0.0
    assert (d[-1] - (x[-1] - x[0])) / (x[-1] - x[0]) == pytest.approx(0.01, abs=0.01)  # 1.4 %
    p = profiler(prof, DX, rng, noise_m=0.4e-3, scale=0.0)
    assert np.std(p - prof) == pytest.approx(0.4e-3, rel=0.1)
    shifted = profiler(prof, DX, rng, noise_m=0.0, scale=0.002)
    k = prof.size // 2
    assert shifted[k] == pytest.approx(np.interp(k * DX / 1.002, np.arange(prof.size) * DX, prof))
