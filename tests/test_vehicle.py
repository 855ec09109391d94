"""Quarter-car: Newmark against scipy.signal.lsim and the bilinear transform; the nonlinear
car's Runge-Kutta scheme against scipy.integrate.solve_ivp of the documented equations."""

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from roadest import iso8608, vehicle

CAR = vehicle.PAPER_CAR
SPEED = 15.0


def _class_c_road(dt, seed=5, length=60.0):
    prof = iso8608.taper(iso8608.profile("C", length, 0.05, np.random.default_rng(seed)), 0.05, 5.0)
    return vehicle.road_to_time(prof, 0.05, SPEED, dt)


def test_paper_car_is_table_1():
    table_1 = {"m1": 372.0, "m2": 59.0, "k1": 36540.0, "k2": 242000.0, "c1": 3300.0}
    # The paper's car: Table 1, and the linear model (no tyre damping, symmetric damper, linear
    # spring, no bump stop, no lift-off).
    assert CAR.as_dict() == {
        **table_1,
        "c2": 0.0,
        "damper_ratio": 1.0,
        "k3": 0.0,
        "bump_stop_m": np.inf,
        "k_bump": 0.0,
        "lift_off": False,
    }
    assert CAR.is_linear and vehicle.QuarterCar(**table_1) == CAR
    assert set(vehicle.UNITS) == set(vehicle.ALL_FIELDS)


def test_newmark_matches_lsim_at_1ms():
    dt = 1e-3
    road = _class_c_road(dt)
    t = np.arange(road.size) * dt
    res = vehicle.simulate(CAR, road, dt)
    _, y, _ = scipy.signal.lsim(vehicle.state_space(CAR), road, t)
    for k, name in enumerate(["a1", "a2", "deflection", "x1", "x2"]):
        ours = getattr(res, name)
        assert np.max(np.abs(ours - y[:, k])) < 2e-3 * np.max(np.abs(y[:, k])), name


def test_newmark_error_is_second_order():
    # A smooth road (two in-band sinusoids, started from rest) evaluated exactly at any t;
    # the reference is lsim on a 20x finer grid.
    def road_at(t):
        x = SPEED * t
        ramp = np.minimum(x / 10.0, 1.0) ** 2
        return ramp * (0.01 * np.sin(2 * np.pi * 0.12 * x) + 0.003 * np.sin(2 * np.pi * 0.6 * x))

    duration = 4.0
    fine_dt = 2.5e-5
    tf = np.arange(int(round(duration / fine_dt)) + 1) * fine_dt
    _, yf, _ = scipy.signal.lsim(vehicle.state_space(CAR), road_at(tf), tf)
    errors = []
    dts = [2e-3, 1e-3, 5e-4]
    for dt in dts:
        t = np.arange(int(round(duration / dt)) + 1) * dt
        a1 = vehicle.simulate(CAR, road_at(t), dt).a1
        ref = yf[:: int(round(dt / fine_dt)), 0]
        errors.append(np.max(np.abs(a1 - ref)))
    orders = np.diff(np.log(errors)) / np.diff(np.log(dts))
    assert np.all(np.abs(orders - 2.0) < 0.3), orders


def test_vectorised_matches_single_calls():
    dt = 1e-3
    road = _class_c_road(dt, length=30.0)
    m1 = np.array([250.0, 372.0, 520.0])
    batch = vehicle.simulate(CAR.replace(m1=m1), np.tile(road, (3, 1)), dt)
    for i, m in enumerate(m1):
        single = vehicle.simulate(CAR.replace(m1=m), road, dt)
        for name in ("x1", "x2", "v1", "v2", "a1", "a2"):
            np.testing.assert_allclose(
                getattr(batch, name)[i], getattr(single, name), rtol=1e-12, atol=1e-15
            )
    assert not np.allclose(batch.a1[0], batch.a1[2])
    # take(): the cars of some samples, as the workflow's blocks use them
    part = vehicle.simulate(CAR.replace(m1=m1).take(slice(1, 3)), np.tile(road, (2, 1)), dt)
    np.testing.assert_allclose(part.a1, batch.a1[1:], rtol=1e-12, atol=1e-15)
    assert CAR.replace(m1=m1).take(2).m1 == 520.0 and CAR.replace(m1=m1).take(2).n_samples is None


def test_constant_road_offset_rests():
    road = np.full(2000, 0.037)
    res = vehicle.simulate(CAR, road, 1e-3)
    np.testing.assert_allclose(res.x1, 0.037, atol=1e-12)
    np.testing.assert_allclose(res.x2, 0.037, atol=1e-12)
    # Newmark recovers a from displacement increments times 1/(beta dt^2) = 4e6 s^-2, so
    # round-off of 1e-17 m shows as ~1e-11 m/s^2.
    np.testing.assert_allclose(res.a1, 0.0, atol=1e-9)
    np.testing.assert_allclose(res.deflection, 0.0, atol=1e-12)


def test_frequency_response_matches_state_space():
    f = np.array([0.5, 1.5, 8.0, 11.0, 30.0])
    ours = vehicle.frequency_response(CAR, f)
    A, B, C, D = vehicle.state_space(CAR)
    # C (sI - A)^-1 B + D, solved numerically at each frequency.
    h = np.array([(C @ np.linalg.solve(2j * np.pi * fk * np.eye(4) - A, B) + D)[:, 0] for fk in f])
    for k, name in enumerate(["a1", "a2", "deflection", "x1", "x2"]):
        np.testing.assert_allclose(ours[name], h[:, k], rtol=1e-10)


def test_natural_frequencies():
    f_body, f_hop = CAR.natural_frequencies()
    w2 = np.sort(
        np.linalg.eigvals(
            np.linalg.solve(np.diag([372, 59.0]), [[36540, -36540], [-36540, 36540 + 242000]])
        ).real
    )
    np.testing.assert_allclose([f_body, f_hop], np.sqrt(w2) / (2 * np.pi))


def test_road_to_time():
    prof = np.arange(11.0)  # x = 0..10 m at dx = 1 m, elevation = x
    r = vehicle.road_to_time(prof, 1.0, 2.0, 0.1)
    np.testing.assert_allclose(r, 2.0 * 0.1 * np.arange(51))
    with pytest.raises(ValueError, match="needs"):
        vehicle.road_to_time(prof, 1.0, 2.0, 0.1, duration=6.0)


@pytest.mark.parametrize(
    "field, value",
    [("m1", 0.0), ("m2", -59.0), ("k1", np.nan), ("k2", np.inf), ("c1", [3300.0, -1.0])],
)
def test_bad_vehicle_parameters(field, value):
    with pytest.raises(ValueError, match=field):
        CAR.replace(**{field: value})


def test_bad_simulate_input():
    road = np.zeros(100)
    with pytest.raises(ValueError, match="dt"):
        vehicle.simulate(CAR, road, 0.0)
    with pytest.raises(ValueError, match="dt must be <="):
        vehicle.simulate(CAR, road, 0.02)
    with pytest.raises(ValueError, match="road"):
        vehicle.simulate(CAR, np.array([0.0, np.nan, 0.0]), 1e-3)
    with pytest.raises(ValueError, match=r"shape \(3, n\)"):
        vehicle.simulate(CAR.replace(m1=[300.0, 372.0, 400.0]), np.zeros((2, 100)), 1e-3)
    with pytest.raises(ValueError, match=r"shape \(3, n\)"):
        vehicle.simulate(CAR.replace(m1=[300.0, 372.0, 400.0]), road, 1e-3)
    with pytest.raises(ValueError, match="same length"):
        vehicle.QuarterCar(m1=[1.0, 2.0], m2=[1.0, 2.0, 3.0], k1=1.0, k2=1.0, c1=1.0)
    with pytest.raises(ValueError, match="speed"):
        vehicle.road_to_time(road, 0.05, -3.0, 1e-3)


# --- the car beyond the paper -------------------------------------------------------------


def _hump_road(dt, duration=3.0, height=0.06, width=0.6, at=1.0):
    """A 6 cm cos^2 hump, 0.6 m long, passed at 15 m/s: it throws the wheel off the road."""
    x = SPEED * (np.arange(int(round(duration / dt)) + 1) * dt - at)
    return np.where(np.abs(x) < width / 2, height * np.cos(np.pi * x / width) ** 2, 0.0)


def _reference(car, road, dt):
    """solve_ivp (DOP853) of the module's equations, written out here in (x1, x2, v1, v2).

    The road is the same piecewise-linear function of time as in ``simulate`` (the slope of
    each step as its velocity); the accelerations at the grid times come from the equations
    with the road velocity of ``numpy.gradient`` (mean of the two neighbouring slopes)."""
    m1, m2, k1, k2, c1, c2 = (float(getattr(car, f)) for f in ("m1", "m2", "k1", "k2", "c1", "c2"))
    q, s, kb, k3 = car.damper_ratio, car.bump_stop_m, car.k_bump, car.k3
    c_comp, c_reb = 2 * c1 / (1 + q), 2 * c1 * q / (1 + q)
    weight = (m1 + m2) * 9.81
    slopes = np.diff(road) / dt

    def forces(x1, x2, v1, v2, r, rd):
        d, dv = x1 - x2, v1 - v2
        spring = k1 * d + k3 * d**3 + (kb * (abs(d) - s) * np.sign(d) if abs(d) > s else 0.0)
        damper = (c_reb if dv > 0 else c_comp) * dv
        tyre = k2 * (r - x2) + c2 * (rd - v2)
        if car.lift_off:
            tyre = max(tyre, -weight)
        return spring + damper, tyre

    def rhs(t, y):
        i = min(int(t / dt), road.size - 2)
        f, ft = forces(*y, road[i] + (t - i * dt) * slopes[i], slopes[i])
        return [y[2], y[3], -f / m1, (f + ft) / m2]

    t = np.arange(road.size) * dt
    y0 = [road[0], road[0], 0.0, 0.0]
    sol = scipy.integrate.solve_ivp(
        rhs, (0, t[-1]), y0, method="DOP853", t_eval=t, rtol=1e-10, atol=1e-13, max_step=dt
    )
    assert sol.success
    u = np.gradient(road, dt)
    f = np.array([forces(*y, r, rd) for y, r, rd in zip(sol.y.T, road, u)])
    x1, x2, v1, v2 = sol.y
    out = {"x1": x1, "x2": x2, "v1": v1, "v2": v2, "a1": -f[:, 0] / m1, "a2": f.sum(1) / m2}
    return out, int(np.sum(k2 * (road - x2) + c2 * (u - v2) < -weight))


# (case, car, road class, dt, tolerance): the largest error over x1, x2, v1, v2, a1, a2
# relative to each signal's peak measured 9.9e-5, 1.6e-6, 2.0e-4, 5.0e-4 (3 sub-steps),
# 2.8e-4, 1.3e-4; kinks (the damper at d' = 0, the stop, the take-off) cost RK4 its order.
NONLINEAR_CASES = [
    ("damper 1:3", CAR.replace(damper_ratio=3.0), "C", 1e-3, 3e-4),
    ("cubic spring", CAR.replace(k3=3e8), "D", 1e-3, 6e-6),
    ("bump stop", CAR.replace(bump_stop_m=0.01, k_bump=10 * 36540.0), "D", 1e-3, 6e-4),
    ("bump stop, sub-steps", CAR.replace(bump_stop_m=0.01, k_bump=10 * 36540.0), "D", 5e-3, 1.5e-3),
    (
        "lift-off, c2, damper",
        CAR.replace(lift_off=True, c2=300.0, damper_ratio=3.0),
        "F",
        1e-3,
        1e-3,
    ),
    ("lift-off on a hump", CAR.replace(lift_off=True), "hump", 1e-3, 4e-4),
]


@pytest.mark.heavy
@pytest.mark.parametrize(
    "car, road_class, dt, tol",
    [c[1:] for c in NONLINEAR_CASES],
    ids=[c[0] for c in NONLINEAR_CASES],
)
def test_nonlinear_car_matches_solve_ivp(car, road_class, dt, tol):
    if road_class == "hump":
        road = _hump_road(dt)
    else:
        prof = iso8608.profile(road_class, 30.0, 0.05, np.random.default_rng(11))
        road = vehicle.road_to_time(iso8608.taper(prof, 0.05, 5.0), 0.05, SPEED, dt)
    assert not car.is_linear
    ref, flying = _reference(car, road, dt)
    ours = vehicle.simulate(car, road, dt)
    linear = vehicle.simulate(car.linearised(), road, dt)
    for name, want in ref.items():
        peak = np.max(np.abs(want))
        assert np.max(np.abs(getattr(ours, name) - want)) < tol * peak, name
    # The nonlinearity matters here: the linearised car is off by far more than the tolerance.
    assert np.max(np.abs(linear.a1 - ref["a1"])) > 100 * tol * np.max(np.abs(ref["a1"]))
    if car.lift_off:
        assert flying > 20  # the wheel left the road for tens of steps
    if car.k_bump:
        assert np.max(np.abs(ours.deflection)) > 1.5 * car.bump_stop_m


def test_runge_kutta_core_matches_lsim():
    # A nonlinear car whose nonlinearity stays inactive (lift-off on a class C road: the tyre
    # keeps pressing) is the linear car; lsim's first-order hold is exact for the piecewise-
    # linear road, so this measures the Runge-Kutta scheme alone: 2.9e-7 at most.
    dt = 1e-3
    road = _class_c_road(dt, length=30.0)
    car = CAR.replace(lift_off=True)
    ours = vehicle.simulate(car, road, dt)
    _, y, x = scipy.signal.lsim(vehicle.state_space(CAR), road, np.arange(road.size) * dt)
    assert np.min(CAR.k2 * (road - x[:, 1])) > -(CAR.m1 + CAR.m2) * vehicle.G  # never flies
    for k, name in enumerate(["a1", "a2", "deflection", "x1", "x2"]):
        assert np.max(np.abs(getattr(ours, name) - y[:, k])) < 1e-6 * np.max(np.abs(y[:, k])), name


def test_tyre_damping_matches_lsim():
    # Measured max error / peak: a1 5.8e-4, a2 7.1e-4, deflection 3.0e-4, x1 1.9e-5, x2 1.1e-4
    # (the paper's car: 6.3e-4, 7.6e-4, 3.2e-4, 2.0e-5, 1.2e-4).
    dt = 1e-3
    road = _class_c_road(dt)
    car = CAR.replace(c2=300.0)
    assert car.is_linear
    u = vehicle.road_velocity(road, dt)
    res = vehicle.simulate(car, road, dt)
    ss = vehicle.state_space(car, road_velocity=True)
    _, y, _ = scipy.signal.lsim(ss, np.column_stack([road, u]), np.arange(road.size) * dt)
    _, y0, _ = scipy.signal.lsim(vehicle.state_space(CAR), road, np.arange(road.size) * dt)
    tols = {"a1": 2e-3, "a2": 2e-3, "deflection": 1e-3, "x1": 1e-4, "x2": 4e-4}
    for k, name in enumerate(["a1", "a2", "deflection", "x1", "x2"]):
        peak = np.max(np.abs(y[:, k]))
        assert np.max(np.abs(getattr(res, name) - y[:, k])) < tols[name] * peak, name
    # ... and the tyre damper matters: 17 % of a2's peak, 9 % of a1's.
    assert np.max(np.abs(y[:, 1] - y0[:, 1])) > 0.1 * np.max(np.abs(y0[:, 1]))


def test_tyre_damping_newmark_is_the_bilinear_transform():
    # Newmark on [r, u] is exactly scipy's bilinear discretisation of the two-input model (from
    # a flat start, where both start from the zero state): measured 2.2e-12 of the peak.
    dt = 1e-3
    road = np.concatenate([np.zeros(5), _class_c_road(dt, length=30.0)])
    car = CAR.replace(c2=300.0, m1=300.0)
    res = vehicle.simulate(car, road, dt)
    A, B, C, D = vehicle.state_space(car, road_velocity=True)
    dsys = scipy.signal.cont2discrete((A, B, C, D), dt, method="bilinear")
    u = vehicle.road_velocity(road, dt)
    _, y, _ = scipy.signal.dlsim(dsys, np.column_stack([road, u]))
    for k, name in enumerate(["a1", "a2", "deflection", "x1", "x2"]):
        peak = np.max(np.abs(y[:, k]))
        assert np.max(np.abs(getattr(res, name) - y[:, k])) < 1e-11 * peak, name


def test_frequency_response_with_tyre_damping_matches_state_space():
    car = CAR.replace(c2=300.0)
    f = np.array([0.5, 1.5, 8.0, 11.0, 30.0])
    ours = vehicle.frequency_response(car, f)
    A, B, C, D = vehicle.state_space(car, road_velocity=True)
    h = []
    for fk in f:  # input r with r' = s r: C (sI - A)^-1 (B_r + s B_v) + D_r + s D_v
        s = 2j * np.pi * fk
        h.append(C @ np.linalg.solve(s * np.eye(4) - A, B @ [1.0, s]) + D @ [1.0, s])
    h = np.array(h)
    for k, name in enumerate(["a1", "a2", "deflection", "x1", "x2"]):
        np.testing.assert_allclose(ours[name], h[:, k], rtol=1e-10)
    assert not np.allclose(ours["a2"], vehicle.frequency_response(CAR, f)["a2"], rtol=0.01)
    # per-sample c2
    per = vehicle.frequency_response(CAR.replace(c2=[0.0, 300.0]), f)
    np.testing.assert_allclose(per["a1"][1], ours["a1"], rtol=1e-12)
    with pytest.raises(ValueError, match="road_velocity=True"):
        vehicle.state_space(car)
    # without tyre damping the second input column is zero and the first is the old model
    A0, B0, C0, D0 = vehicle.state_space(CAR, road_velocity=True)
    np.testing.assert_array_equal(B0[:, 1], 0.0)
    np.testing.assert_array_equal(B0[:, :1], vehicle.state_space(CAR)[1])


def test_nonlinear_car_is_described_by_its_linearisation_about_rest():
    car = CAR.replace(damper_ratio=3.0, k3=1e8, bump_stop_m=0.05, k_bump=1e5, lift_off=True)
    f = np.array([1.0, 10.0])
    lin = vehicle.frequency_response(car.linearised(), f)
    for name, value in vehicle.frequency_response(car, f).items():
        np.testing.assert_array_equal(value, lin[name])
    assert car.linearised().is_linear and car.linearised().c1 == car.c1


def test_damper_split_and_is_linear():
    car = CAR.replace(damper_ratio=3.0)
    # c1 is the mean; ratio rebound / compression
    assert car.compression_damping == pytest.approx(1650.0)
    assert car.rebound_damping == pytest.approx(4950.0)
    assert CAR.replace(c2=500.0).is_linear
    for change in (
        {"damper_ratio": 2.0},
        {"k3": 1.0},
        {"bump_stop_m": 0.05, "k_bump": 1e5},
        {"lift_off": True},
    ):
        assert not CAR.replace(**change).is_linear, change
    assert CAR.replace(k_bump=1e5).is_linear  # a rate without a finite clearance is inactive
    mixed = CAR.replace(damper_ratio=[1.0, 3.0], lift_off=np.array([False, False]))
    np.testing.assert_array_equal(mixed.linear_samples(), [True, False])
    assert not mixed.is_linear and mixed.take(0).is_linear and mixed.take([1]).n_samples == 1
    rebuilt = vehicle.QuarterCar(**mixed.as_dict())
    np.testing.assert_array_equal(rebuilt.damper_ratio, mixed.damper_ratio)


def test_nonlinear_samples_do_not_depend_on_their_block():
    # Mixed block: linear rows (Newmark), nonlinear rows (RK4), one that needs sub-steps at
    # dt = 5 ms; each row must equal its own single call bit for bit.
    dt = 5e-3
    road = _class_c_road(dt, length=30.0) * 3.0
    rows = np.stack([road, 0.5 * road, road[::-1], 1.5 * road])
    car = CAR.replace(
        damper_ratio=np.array([1.0, 3.0, 1.0, 2.0]),
        lift_off=np.array([False, True, False, False]),
        k_bump=np.array([0.0, 0.0, 0.0, 1e6]),
        bump_stop_m=np.array([np.inf, np.inf, np.inf, 0.01]),
        c2=np.array([300.0, 0.0, 0.0, 100.0]),
    )
    assert list(vehicle._rk4_substeps(car, dt, 4)[[1, 3]]) == [2, 4]  # two RK4 groups
    batch = vehicle.simulate(car, rows, dt)
    for i in range(4):
        single = vehicle.simulate(car.take(i), rows[i], dt)
        for name in ("x1", "x2", "v1", "v2", "a1", "a2"):
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(single, name), name)
    np.testing.assert_array_equal(batch.a1[1:2], vehicle.simulate(car.take([1]), rows[1:2], dt).a1)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"c2": -1.0}, r"c2 must be finite and >= 0 \(allowed range \[0, inf\)\)"),
        ({"c2": [300.0, np.nan]}, "c2"),
        ({"damper_ratio": 0.0}, r"damper_ratio must be finite and > 0"),
        ({"damper_ratio": -2.0}, "damper_ratio"),
        ({"k3": -1e6}, "k3"),
        ({"k_bump": -1.0}, "k_bump"),
        ({"bump_stop_m": 0.0}, r"bump_stop_m must be > 0 m"),
        ({"bump_stop_m": np.nan}, "bump_stop_m"),
        ({"bump_stop_m": 0.05}, "k_bump must be > 0"),
        ({"lift_off": "yes"}, "lift_off must be a bool"),
        ({"lift_off": 1}, "lift_off must be a bool"),
        ({"c2": [1.0, 2.0], "m1": [1.0, 2.0, 3.0]}, "same length"),
    ],
)
def test_bad_new_vehicle_parameters(change, match):
    with pytest.raises(ValueError, match=match):
        CAR.replace(**change)
