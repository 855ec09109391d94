"""Half-car with a phone on a holder, against independent references: scipy.signal.lsim on the
equations written out here by hand, closed-form modes, the quarter-car as the limit of
decoupled axles, the holder's closed-form transfer function and the wheelbase notch."""

import numpy as np
import pytest
import scipy.signal

from roadest import halfcar, iso8608, vehicle

CAR = halfcar.SEDAN
DX = 0.05


def _road(length=120.0, seed=3, road_class="C"):
    prof = iso8608.profile(road_class, length, DX, np.random.default_rng(seed))
    return iso8608.taper(prof, DX, 5.0)


def _hand_state_space(c):
    """The module docstring's equations of motion, written out term by term.

    State [z, th, zf, zr, zp, z', th', zf', zr', zp'], inputs [rf, rr]; outputs phone and
    heave accelerations, front travel."""
    M, I, a, b, xp = c.m_body, c.i_pitch, c.a, c.b, c.x_phone
    kf, cf, kr, cr = c.k_front, c.c_front, c.k_rear, c.c_rear
    ktf, ktr, mf, mr = c.k_tyre_front, c.k_tyre_rear, c.m_wheel_front, c.m_wheel_rear
    w, zt = 2 * np.pi * c.holder_hz, c.holder_zeta
    A = np.zeros((10, 10))
    A[:5, 5:] = np.eye(5)
    # F_f = kf (zf - z - a th) + cf (zf' - z' - a th'); F_r likewise with -b.
    Ff = np.zeros(10)
    Ff[[0, 1, 2, 5, 6, 7]] = [-kf, -kf * a, kf, -cf, -cf * a, cf]
    Fr = np.zeros(10)
    Fr[[0, 1, 3, 5, 6, 8]] = [-kr, kr * b, kr, -cr, cr * b, cr]
    A[5] = (Ff + Fr) / M
    A[6] = (a * Ff - b * Fr) / I
    A[7] = -Ff / mf
    A[7, 2] -= ktf / mf
    A[8] = -Fr / mr
    A[8, 3] -= ktr / mr
    # z_p'' = w^2 (z + xp th - zp) + 2 zt w (z' + xp th' - zp')
    A[9, [0, 1, 4, 5, 6, 9]] = np.array(
        [w**2, w**2 * xp, -(w**2), 2 * zt * w, 2 * zt * w * xp, -2 * zt * w]
    )
    B = np.zeros((10, 2))
    B[7, 0], B[8, 1] = ktf / mf, ktr / mr
    C = np.vstack([A[9], A[5], np.eye(10)[0] + a * np.eye(10)[1] - np.eye(10)[2]])
    D = np.vstack([B[9], B[5], np.zeros(2)])
    return A, B, C, D


def test_simulate_matches_lsim_of_hand_written_equations():
    car = CAR.replace(x_phone=0.7, holder_hz=14.0, holder_zeta=0.08)
    road, dt, v = _road(), 5e-4, 15.0
    t = np.arange(int(90.0 / v / dt)) * dt
    # speeding up from 15 to 21 m/s at 1 m/s^2; the rear axle starts on the flat road before the profile
    s = 5.0 + v * t + 0.5 * 1.0 * t**2
    res = halfcar.simulate(car, road, DX, s, dt)
    x = np.arange(road.size) * DX
    u = np.stack([np.interp(s, x, road), np.interp(s - car.wheelbase, x, road)], axis=-1)
    A, B, C, D = _hand_state_space(car)
    x0 = -np.linalg.solve(A, B @ u[0])  # at rest in equilibrium on the first road heights
    _, y, _ = scipy.signal.lsim((A, B, C, D), u, t, X0=x0)
    for k, name in enumerate(["phone", "heave", "deflection_front"]):
        err = np.max(np.abs(getattr(res, name) - y[:, k])) / np.max(np.abs(y[:, k]))
        assert err < 5e-3, (name, err)  # measured 1.5e-3, 2.6e-4, 7e-5 (bilinear vs lsim's hold)


def _quarter_car_modes(m1, m2, k1, k2):
    tr = k1 / m1 + (k1 + k2) / m2
    det = k1 * k2 / (m1 * m2)
    disc = np.sqrt(tr**2 - 4 * det)
    return np.sqrt([(tr - disc) / 2, (tr + disc) / 2]) / (2 * np.pi)


def test_symmetric_car_modes_in_closed_form():
    # a = b, equal axles: heave and pitch decouple. Heave is a quarter-car with m1 = M / 2,
    # pitch one with m1 = I / (2 a^2) (the body point at an axle), each with its wheel hop.
    a, k, kt, mu = 1.35, 26e3, 200e3, 40.0
    car = CAR.replace(a=a, b=a, k_front=k, k_rear=k, k_tyre_front=kt, k_tyre_rear=kt,
                      m_wheel_front=mu, m_wheel_rear=mu)  # fmt: skip
    M, I = car.m_body, car.i_pitch
    heave = _quarter_car_modes(M / 2, mu, k, kt)
    pitch = _quarter_car_modes(I / (2 * a**2), mu, k, kt)
    expected = np.sort(np.r_[heave, pitch, car.holder_hz])
    ours = halfcar.natural_frequencies(car)
    assert np.allclose(ours, expected, rtol=1e-9)
    # The undamped state matrix's eigenvalues: +-2 pi i f for the same frequencies.
    undamped = car.replace(c_front=1e-9, c_rear=1e-9, holder_zeta=1e-9)
    lam = np.linalg.eigvals(halfcar.state_space(undamped)[0])
    f_eig = np.sort(lam.imag[lam.imag > 0]) / (2 * np.pi)
    assert np.allclose(f_eig, expected, rtol=1e-6)
    # Textbook approximations: k_eq the suspension and tyre in series; wheel hop
    # sqrt((k + kt) / mu) / 2 pi (the body held still).
    k_eq = k * kt / (k + kt)
    assert heave[0] == pytest.approx(np.sqrt(2 * k_eq / M) / (2 * np.pi), rel=0.02)  # 0.6 %
    assert pitch[0] == pytest.approx(np.sqrt(2 * k_eq * a**2 / I) / (2 * np.pi), rel=0.02)
    assert heave[1] == pytest.approx(np.sqrt((k + kt) / mu) / (2 * np.pi), rel=0.02)  # 0.4 %


def test_decoupled_axles_are_quarter_cars():
    # Dynamic index I / (M a b) = 1: the front axle's body point moves as a quarter-car of
    # sprung mass M b / L, whatever the rear road does.
    car = CAR.replace(i_pitch=CAR.m_body * CAR.a * CAR.b, x_phone=CAR.a, holder_hz=None)
    dt, v = 1e-3, 12.0
    road = _road()
    t = np.arange(int(100.0 / v / dt)) * dt
    res = halfcar.simulate(car, road, DX, v * t, dt)
    qc = vehicle.QuarterCar(m1=car.m_body * car.b / car.wheelbase, m2=car.m_wheel_front,
                            k1=car.k_front, k2=car.k_tyre_front, c1=car.c_front)  # fmt: skip
    ref = vehicle.simulate(qc, res.road_front, dt)
    err = np.max(np.abs(res.phone - ref.a1)) / np.max(np.abs(ref.a1))
    assert err < 1e-9, err  # measured 3e-12 (both the bilinear transform)
    err = np.max(np.abs(res.deflection_front - ref.deflection)) / np.max(np.abs(ref.deflection))
    assert err < 1e-9, err  # measured 1e-11


def test_holder_is_a_one_dof_oscillator():
    f = np.linspace(0.2, 40.0, 300)
    h = halfcar.axle_responses(CAR, f)
    w, z = 2 * np.pi * CAR.holder_hz, CAR.holder_zeta
    s = 2j * np.pi * f
    closed = (w**2 + 2 * z * w * s) / (s**2 + 2 * z * w * s + w**2)
    for axle in (0, 1):
        assert np.allclose(h["phone"][axle] / h["body_at_phone"][axle], closed, rtol=1e-9)
    # in time: the holder's closed-form filter run by lsim on the simulated body point
    dt, v = 1e-3, 15.0
    t = np.arange(int(80.0 / v / dt)) * dt
    res = halfcar.simulate(CAR, _road(), DX, 10.0 + v * t, dt)
    _, y, _ = scipy.signal.lsim(([2 * z * w, w**2], [1.0, 2 * z * w, w**2]), res.body_at_phone, t)
    err = np.max(np.abs(res.phone - y)) / np.max(np.abs(y))
    assert err < 5e-3, err  # measured 2.9e-3 (bilinear vs lsim's linear hold at 12 Hz)
    rigid = CAR.replace(holder_hz=None)
    r2 = halfcar.simulate(rigid, _road(), DX, 10.0 + v * t, dt)
    assert np.allclose(r2.phone, r2.body_at_phone) and np.allclose(r2.phone, res.body_at_phone)


def test_wheelbase_notch_at_odd_half_wavelengths():
    car = CAR.replace(a=1.35, b=1.35, k_rear=CAR.k_front, c_rear=CAR.c_front,
                      m_wheel_rear=CAR.m_wheel_front, x_phone=0.0)  # fmt: skip
    L, v = car.wheelbase, 15.0
    notches = v * (2 * np.arange(3) + 1) / (2 * L)
    h = halfcar.frequency_response(car, notches, v)
    near = halfcar.frequency_response(car, notches * 1.15, v)
    assert np.all(np.abs(h["heave"]) < 1e-9 * np.abs(near["heave"]))
    assert np.all(np.abs(h["pitch"]) > 0.1 * np.abs(near["pitch"]))  # pitch is not notched
    # in time: a sinusoidal road of wavelength 2 L drives pitch and no heave
    dt = 2e-3
    x = np.arange(0, 400.0, DX)
    road = 0.01 * np.sin(np.pi * x / L) * np.minimum(x / 20.0, 1.0)
    t = np.arange(int(300.0 / v / dt)) * dt
    res = halfcar.simulate(car, road, DX, 50.0 + v * t, dt)
    tail = t > 10.0
    ratio = np.std(res.heave[tail]) / (np.std(res.pitch[tail]) * car.a)
    assert ratio < 1e-9, ratio  # measured 1.2e-14


def test_frequency_response_matches_simulated_sine():
    car, v, dt = CAR, 12.0, 1e-3
    n_road = 0.15  # cycles/m: 1.8 Hz
    x = np.arange(0, 500.0, DX)
    road = 0.01 * np.sin(2 * np.pi * n_road * x) * np.minimum(x / 30.0, 1.0)
    t = np.arange(int(400.0 / v / dt)) * dt
    res = halfcar.simulate(car, road, DX, 60.0 + v * t, dt)
    tail = t > 15.0
    f = n_road * v
    H = halfcar.frequency_response(car, f, v)["phone"]
    # least-squares amplitude and phase of the steady state against the front road's sine
    basis = np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)], axis=-1)[tail]
    coef_r = np.linalg.lstsq(basis, res.road_front[tail], rcond=None)[0]
    coef_y = np.linalg.lstsq(basis, res.phone[tail], rcond=None)[0]
    ratio = complex(coef_y[0], coef_y[1]) / complex(coef_r[0], coef_r[1])
    # sin/cos coefficients (s, c) of A sin(wt + p): s + i c = A e^{i p}; the ratio is H
    assert abs(ratio - H) < 1e-4 * abs(H), (ratio, H)  # measured 1e-5


def test_specific_force_is_gravity_plus_phone_for_a_flat_phone():
    dt, v = 2e-3, 15.0
    t = np.arange(int(80.0 / v / dt)) * dt
    res = halfcar.simulate(CAR, _road(road_class="D"), DX, 10.0 + v * t, dt)
    sf = res.specific_force()
    dyn = sf - sf.mean()
    assert np.max(np.abs(dyn - (res.phone - res.phone.mean()))) < 1e-3 * np.std(res.phone)
    # at rest on a flat road, a phone tilted by alpha reads g cos(alpha)
    flat = halfcar.simulate(CAR, np.zeros(2000), DX, 10.0 + v * t, dt)
    assert np.allclose(flat.specific_force(0.1), halfcar.G * np.cos(0.1), rtol=1e-12)


@pytest.mark.parametrize(
    "change, words",
    [
        ({"m_body": -1.0}, "m_body must be a finite number > 0"),
        ({"x_phone": 5.0}, "x_phone must be a number in [-2.5, 2.2] m"),
        ({"holder_hz": 500.0}, "holder_hz must be in [0.5, 200.0] Hz"),
        ({"holder_zeta": 0.0}, "holder_zeta must be a finite number > 0"),
        ({"c_tyre_front": -5.0}, "c_tyre_front must be a finite number >= 0"),
    ],
)
def test_bad_parameters_raise_one_clear_line(change, words):
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
        CAR.replace(**change)


def test_bad_drive_raises():
    road = _road(length=50.0)
    with pytest.raises(ValueError, match=r"distance_at_t must lie within the profile"):
        halfcar.simulate(CAR, road, DX, np.linspace(0, 60.0, 500), 1e-3)
    with pytest.raises(ValueError, match=r"dt must be <="):
        halfcar.simulate(CAR, road, DX, np.linspace(0, 40.0, 50), 0.05)
    with pytest.raises(ValueError, match="road_velocity=True"):
        halfcar.state_space(CAR.replace(c_tyre_front=100.0))


def _hand_rigid_mount_with_tyre_damping(c):
    """The equations of motion of a rigidly mounted phone with a damped tyre (its force
    ``k_t (r - z_w) + c_t (r' - z_w')``), written out term by term.

    State [z, th, zf, zr, z', th', zf', zr'], inputs [rf, rr, rf', rr']; outputs phone
    (``z'' + xp th''``) and heave accelerations, front travel."""
    M, I, a, b, xp = c.m_body, c.i_pitch, c.a, c.b, c.x_phone
    kf, cf, kr, cr = c.k_front, c.c_front, c.k_rear, c.c_rear
    ktf, ktr, mf, mr = c.k_tyre_front, c.k_tyre_rear, c.m_wheel_front, c.m_wheel_rear
    ctf, ctr = c.c_tyre_front, c.c_tyre_rear
    A = np.zeros((8, 8))
    A[:4, 4:] = np.eye(4)
    # F_f = kf (zf - z - a th) + cf (zf' - z' - a th'); F_r likewise with -b.
    Ff = np.zeros(8)
    Ff[[0, 1, 2, 4, 5, 6]] = [-kf, -kf * a, kf, -cf, -cf * a, cf]
    Fr = np.zeros(8)
    Fr[[0, 1, 3, 4, 5, 7]] = [-kr, kr * b, kr, -cr, cr * b, cr]
    A[4] = (Ff + Fr) / M
    A[5] = (a * Ff - b * Fr) / I
    A[6] = -Ff / mf
    A[6, [2, 6]] -= [ktf / mf, ctf / mf]
    A[7] = -Fr / mr
    A[7, [3, 7]] -= [ktr / mr, ctr / mr]
    B = np.zeros((8, 4))
    B[6, [0, 2]] = ktf / mf, ctf / mf
    B[7, [1, 3]] = ktr / mr, ctr / mr
    C = np.vstack([A[4] + xp * A[5], A[4], np.eye(8)[0] + a * np.eye(8)[1] - np.eye(8)[2]])
    D = np.vstack([B[4] + xp * B[5], B[4], np.zeros(4)])
    return A, B, C, D


def test_tyre_damping_simulation_matches_lsim_of_hand_written_equations():
    car = CAR.replace(c_tyre_front=150.0, c_tyre_rear=150.0, holder_hz=None)
    dt, v = 1e-3, 15.0
    road = _road()
    t = np.arange(int(80.0 / v / dt)) * dt
    s = 10.0 + v * t
    res = halfcar.simulate(car, road, DX, s, dt)
    x = np.arange(road.size) * DX
    u = np.stack([np.interp(s, x, road), np.interp(s - car.wheelbase, x, road)], axis=-1)
    u = np.hstack([u, np.gradient(u, dt, axis=0)])
    A, B, C, D = _hand_rigid_mount_with_tyre_damping(car)
    x0 = -np.linalg.solve(A, B @ np.r_[u[0, :2], 0.0, 0.0])
    _, y, _ = scipy.signal.lsim((A, B, C, D), u, t, X0=x0)
    # measured 7.0e-4, 1.0e-3, 3.2e-4; the same equations without the tyre's damping differ
    # from the simulation by 5.3e-2, 6.6e-2, 2.1e-2
    for k, (name, tol) in enumerate([("phone", 2e-3), ("heave", 3e-3), ("deflection_front", 1e-3)]):
        err = np.max(np.abs(getattr(res, name) - y[:, k])) / np.max(np.abs(y[:, k]))
        assert err < tol, (name, err)
