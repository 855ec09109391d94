"""The ``adaptive`` estimator: identifies the vehicle from the data, then rebuilds the road.

References are independent of the estimator: the true vehicle drawn for each sample, the
true road, closed forms (state-space transfer functions, the wheel equation, an exact power
law), scipy's optimisers and numpy's least squares on the time-domain equations, and the
nominal-model ``wiener`` estimator on the same recordings.
"""

import numpy as np
import pytest
import scipy.fft
import scipy.optimize

from conftest import experiment
from roadest import estimators, iso8608, metrics, noise, vehicle
from roadest.estimators import _adaptive_filter as filt
from roadest.estimators import _adaptive_ident as ident
from roadest.estimators import _adaptive_model as model
from roadest.estimators import adaptive as adaptive_mod

DT = 1e-3
SPEED = 15.0
DX = 0.05
LENGTH = 100.0
MARGIN = 20.0
N_SAMPLES = 20
NOMINAL = vehicle.PAPER_CAR


def _recording(seed, off, snr_db, n=N_SAMPLES, length=LENGTH, waviness=2.0, **car_fields):
    """Class C road, a vehicle whose m1, k1 and c1 are each ``off`` above or below nominal."""
    rng = np.random.default_rng(seed)
    prof = iso8608.profile("C", length, DX, rng, n_profiles=n, waviness=waviness)
    road = vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)
    signs = rng.choice([-1.0, 1.0], size=(3, n))
    m1, k1, c1 = (
        getattr(NOMINAL, k) * (1.0 + off * sg) for k, sg in zip(("m1", "k1", "c1"), signs)
    )
    true_car = NOMINAL.replace(
        m1=m1, k1=k1, c1=c1, m2=np.full(n, NOMINAL.m2), k2=np.full(n, NOMINAL.k2), **car_fields
    )
    clean = vehicle.simulate(true_car, road, DT).sensors()
    observed = {s: noise.add_noise(x, snr_db, rng) for s, x in clean.items()}
    return observed, road, true_car


@pytest.fixture(scope="module")
def far_off():
    """The true vehicle 40 % off nominal in every parameter, 20 dB on every sensor."""
    observed, road, true_car = _recording(seed=7, off=0.4, snr_db=20.0)
    est, info = estimators.estimate_with_info("adaptive", observed, DT, SPEED, NOMINAL)
    return observed, road, true_car, est, info


# ----------------------------------------------------------------------------- the model


def _state_space_response(m1, m2, k1, k2, c1, c2, f):
    """Road -> (a1, a2, deflection) from the equations of motion, C (sI - A)^-1 B + D.

    State [x1, x2, v1, v2]; the tyre force k2 (r - x2) + c2 (r' - v2) makes the input
    r + (c2 / k2) r', so the response to r is the one to u = r times (1 + c2 s / k2).
    """
    A = np.array(
        [
            [0, 0, 1, 0],
            [0, 0, 0, 1],
            [-k1 / m1, k1 / m1, -c1 / m1, c1 / m1],
            [k1 / m2, -(k1 + k2) / m2, c1 / m2, -(c1 + c2) / m2],
        ]
    )
    B = np.array([0, 0, 0, k2 / m2])
    out = {"a1": [], "a2": [], "deflection": []}
    for fi in f:
        s = 2j * np.pi * fi
        x = np.linalg.solve(s * np.eye(4) - A, B) * (1 + c2 * s / k2)
        out["a1"].append(s * x[2])
        out["a2"].append(s * x[3])
        out["deflection"].append(x[0] - x[1])
    return {k: np.array(v) for k, v in out.items()}


def test_transfer_matches_the_state_space_model_with_tyre_damping():
    f = np.linspace(0.2, 40.0, 37)
    m1, m2, k1, k2, c1, c2 = 300.0, 55.0, 30000.0, 250000.0, 2500.0, 400.0
    ref = _state_space_response(m1, m2, k1, k2, c1, c2, f)
    H, _ = model.transfer(
        np.array([m1]), np.array([k1 / m1]), np.array([c1 / m1]), m2, k2, c2, 2j * np.pi * f
    )
    for k in ref:
        np.testing.assert_allclose(H[k][0], ref[k], rtol=1e-10)


def test_transfer_without_tyre_damping_matches_the_vehicle_module():
    f = np.linspace(0.1, 50.0, 41)
    car = NOMINAL
    ref = vehicle.frequency_response(car, f)
    H, _ = model.transfer(
        np.array([car.m1]), np.array([car.k1 / car.m1]), np.array([car.c1 / car.m1]),
        car.m2, car.k2, 0.0, 2j * np.pi * f,
    )  # fmt: skip
    for k in ("a1", "a2", "deflection"):
        np.testing.assert_allclose(H[k][0], ref[k], rtol=1e-10)


def test_wheel_equation_holds_for_the_road_and_never_for_the_internal_force():
    """m1 A1 + m2 A2 = (k2 + c2 s)(R - X2): the road response satisfies it with R = 1, the
    internal-force response with R = 0 (an internal force never appears as road)."""
    s = 2j * np.pi * np.linspace(0.2, 40.0, 50)
    m1, p, q = np.array([250.0, 500.0]), np.array([90.0, 150.0]), np.array([6.0, 12.0])
    m2, k2, c2 = 59.0, 242000.0, 300.0
    H, G = model.transfer(m1, p, q, m2, k2, c2, s, force=True)
    kt = k2 + c2 * s
    for resp, road in ((H, 1.0), (G, 0.0)):
        lhs = m1[:, None] * resp["a1"] + m2 * resp["a2"]
        rhs = kt * (road - resp["a2"] / s**2)
        np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9 * np.abs(rhs).max())


def test_transfer_derivatives_match_central_differences():
    s = 2j * np.pi * np.linspace(0.3, 40.0, 60)
    theta = np.log([[372.0, 98.0, 8.9], [180.0, 160.0, 14.0]])
    H, dH = model.transfer_and_derivatives(theta, 59.0, 242000.0, 250.0, s)
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        hp = model.transfer(*np.exp(theta + e).T, 59.0, 242000.0, 250.0, s)[0]
        hm = model.transfer(*np.exp(theta - e).T, 59.0, 242000.0, 250.0, s)[0]
        for k in H:
            ref = (hp[k] - hm[k]) / (2 * h)
            np.testing.assert_allclose(dH[i][k], ref, rtol=1e-5, atol=1e-7 * np.abs(ref).max())


# ----------------------------------------------------------------------------- the prior


@pytest.mark.parametrize("kind, coef", [("slope", [2.7]), ("convex", [2.3, 0.15])])
def test_prior_fit_matches_a_direct_log_log_fit_of_an_exact_spectrum(kind, coef):
    """A sensor that sees the road itself (h = 1) with a tiny noise floor and an exact
    (scatter-free) spectrum: the Whittle fit of the prior must be numpy's log-log
    polynomial fit of that spectrum."""
    speed = 15.0
    f = np.linspace(0.3, 42.0, 400)
    L = model.log_n(f, speed)
    log_gd = np.log(4e-4)
    log_s = log_gd - coef[0] * L + (coef[1] * L**2 if kind == "convex" else 0.0) - np.log(speed)
    S = np.exp(log_s)
    N = 1e-9 * S.min()
    g = np.full((1, f.size), 1.0 / N)
    u2 = ((S + N) / N**2)[None, :]  # E|Z|^2 = S + N with h = 1
    like = ident.Whittle({}, {}, 2j * np.pi * f, L, speed, 59.0, 242000.0, 0.0)
    beta0 = model.extend_prior(np.array([[np.log(2.5e-4)]]), kind)
    beta, _ = like.profile_prior(g, u2, beta0, kind, steps=40)
    ref = np.polyfit(L, log_s + np.log(speed), 2 if kind == "convex" else 1)[::-1]
    np.testing.assert_allclose(beta[0, 0], ref[0], atol=1e-6)
    np.testing.assert_allclose(beta[0, 1], -ref[1], atol=1e-6)
    if kind == "convex":
        np.testing.assert_allclose(beta[0, 2], ref[2], atol=1e-6)


def _synthetic_spectra(seed, m1=420.0, p=80.0, q=7.0, w=2.4, snr=30.0, nf=300):
    """Three sensors of a known car seen through a road with a power-law spectrum and
    complex Gaussian periodogram scatter, white noise per sensor."""
    rng = np.random.default_rng(seed)
    speed = 15.0
    f = np.linspace(0.3, 42.0, nf)
    s = 2j * np.pi * f
    L = model.log_n(f, speed)
    t = np.exp(np.log(3e-4) - w * L - np.log(speed))
    H, _ = model.transfer(np.array([m1]), np.array([p]), np.array([q]), 59.0, 242000.0, 0.0, s)
    R = np.sqrt(t / 2) * (rng.standard_normal(nf) + 1j * rng.standard_normal(nf))
    Z, N = {}, {}
    for k, h in H.items():
        sig = h[0] * R
        N[k] = np.array([np.mean(np.abs(sig) ** 2) / snr])
        e = np.sqrt(N[k] / 2) * (rng.standard_normal(nf) + 1j * rng.standard_normal(nf))
        Z[k] = (sig + e)[None, :]
    return ident.Whittle(Z, N, s, L, speed, 59.0, 242000.0, 0.0), np.log([m1, p, q])


def test_pooled_whittle_likelihood_matches_the_gaussian_likelihood_by_linear_algebra():
    """The block-pooled likelihood equals -log p of the bins under a complex Gaussian with
    covariance t h h^H + diag(N) at each block's centre (numpy's slogdet and solve), up to
    the constant sum log det(diag N)."""
    like, truth = _synthetic_spectra(seed=8, nf=120)
    f = like.s.imag / (2 * np.pi)
    blocks = ident.block_ids(f, rel=0.1)
    pooled = ident.Whittle(like.Z, like.N, like.s, like.L, 15.0, 59.0, 242000.0, 0.0, blocks)
    theta = (truth + [0.1, 0.02, -0.05])[None, :]
    beta = np.array([[np.log(3e-4), 2.3]])
    value = pooled(theta, beta, "slope")[0]
    H = pooled.responses(theta)
    X, off = model.design(pooled.L, "slope", 15.0)
    t = np.exp(beta @ X.T + off)[0]
    ref, const = 0.0, 0.0
    sensors = list(like.Z)
    Ndiag = np.diag([like.N[k][0] for k in sensors])
    for j, blk in enumerate(np.unique(blocks)):
        h = np.array([H[k][0, j] for k in sensors])
        cov = t[j] * np.outer(h, np.conj(h)) + Ndiag
        for i in np.flatnonzero(blocks == blk):
            z = np.array([like.Z[k][0, i] for k in sensors])
            ref += np.linalg.slogdet(cov)[1] + np.real(np.conj(z) @ np.linalg.solve(cov, z))
            const += np.linalg.slogdet(Ndiag)[1] + np.real(np.conj(z) @ np.linalg.solve(Ndiag, z))
    np.testing.assert_allclose(value, ref - const, rtol=1e-9, atol=1e-7)
    assert pooled.K.sum() == f.size and pooled.K.max() > 1


def test_m1_search_matches_scipy_bounded_minimisation():
    like, truth = _synthetic_spectra(seed=3)
    p, q = np.exp(truth[1:])
    beta0 = model.extend_prior(np.array([[np.log(3e-4)]]), "slope")
    lo, hi = np.log(372.0 * 0.3), np.log(372.0 * 3.0)
    lm1, _, val = ident.search_m1(like, np.array([p]), np.array([q]), beta0, "slope", lo, hi, 9)

    def profiled(x):
        th = np.array([[x, truth[1], truth[2]]])
        return like.profile_prior(*like.stats(th), beta0.copy(), "slope", 30)[1][0]

    ref = scipy.optimize.minimize_scalar(
        profiled, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6}
    )
    assert abs(lm1[0] - ref.x) < 0.01  # 1 % in m1; the polish refines it
    assert val[0] <= ref.fun + 0.05


def test_polish_reaches_scipys_minimum_of_the_same_likelihood():
    like, truth = _synthetic_spectra(seed=5)
    beta = np.array([[np.log(3e-4), 2.0]])
    start = (truth + [0.15, -0.05, 0.08])[None, :]
    lower, upper = truth - 2.0, truth + 2.0
    th, be, val, conv = ident.polish(like, start, beta, "slope", lower, upper, iters=30)

    def objective(x):
        return like(x[None, :3], x[None, 3:], "slope")[0]

    ref = scipy.optimize.minimize(
        objective, np.concatenate([start[0], beta[0]]), method="Nelder-Mead",
        options={"xatol": 1e-7, "fatol": 1e-9, "maxiter": 20000, "maxfev": 40000},
    )  # fmt: skip
    assert conv[0]
    assert val[0] <= ref.fun + 1e-3
    np.testing.assert_allclose(th[0], ref.x[:3], atol=2e-3)
    np.testing.assert_allclose(be[0], ref.x[3:], atol=2e-3)


# ----------------------------------------------------------------------------- noise


def test_kinematic_null_recovers_known_white_noise():
    """a1 - a2 = d'' exactly (spectral synthesis), plus white noise of known variance."""
    rng = np.random.default_rng(11)
    n, dt = 2**14, 1e-2
    f = scipy.fft.rfftfreq(n, dt)
    shape = np.where((f > 0.2) & (f < 20.0), 1.0 / (1.0 + (f / 3.0) ** 2), 0.0)

    def band_limited():
        c = rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)
        return c * shape

    D = band_limited() * 1e-3
    A2 = band_limited()
    A1 = A2 + (2j * np.pi * f) ** 2 * D
    sig = {
        "a1": scipy.fft.irfft(A1, n),
        "a2": scipy.fft.irfft(A2, n),
        "deflection": scipy.fft.irfft(D, n),
    }
    sigma = {k: 0.3 * np.std(v) for k, v in sig.items()}
    obs = {k: (v + sigma[k] * rng.standard_normal(n))[None, :] for k, v in sig.items()}
    alpha, beta, se = ident.kinematic_null_noise(obs, dt)
    ref_alpha = 2 * dt * (sigma["a1"] ** 2 + sigma["a2"] ** 2)
    ref_beta = 2 * dt * sigma["deflection"] ** 2
    assert abs(alpha[0] / ref_alpha - 1) < 0.1
    assert abs(beta[0] / ref_beta - 1) < 0.15
    assert se[0] < 0.1 * alpha[0]


# ----------------------------------------------------------------------------- damper


def test_asymmetric_damper_fit_matches_time_domain_least_squares():
    """The sprung-mass equation m1 a1 = -k1 d - c_c min(d', 0) - c_r max(d', 0) is linear in
    (k1, c_c, c_r) / m1: numpy's least squares on it in time (true d') and the estimator's
    weighted frequency-domain fit with the |d'| regressor must agree, and find the truth."""
    rng = np.random.default_rng(2)
    prof = iso8608.profile("C", 100.0, DX, rng, n_profiles=2)
    road = vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)
    car = NOMINAL.replace(damper_ratio=3.0)
    res = vehicle.simulate(car, road, DT)
    d, rate = res.x1 - res.x2, res.v1 - res.v2
    X = np.stack([d, np.minimum(rate, 0.0), np.maximum(rate, 0.0)], -1)
    ref = np.array([np.linalg.lstsq(-X[i], res.a1[i], rcond=None)[0] for i in range(2)])
    truth = np.array([car.k1, 2 * car.c1 / 4.0, 2 * car.c1 * 3.0 / 4.0]) / car.m1
    np.testing.assert_allclose(ref, np.tile(truth, (2, 1)), rtol=1e-3)
    absr = np.abs(rate) - np.abs(rate).mean(-1, keepdims=True)
    Z, f = ident.spectra({"a1": res.a1, "deflection": d, "absrate": absr}, DT)
    phi = Z.pop("absrate")
    N = {k: np.full(2, 1e-12 * np.mean(np.abs(v) ** 2)) for k, v in Z.items()}
    sel = (f > 0.5) & (f < 20.0)
    leak = ident.window_leak(d, DT)
    p, q, delta, se = ident.ratio_fit(Z, N, 2j * np.pi * f, sel, 90.0, 9.0, extra=phi, leak=leak)
    fit = np.column_stack([p, q - delta, q + delta])
    np.testing.assert_allclose(fit, ref, rtol=3e-4)
    assert np.all(np.abs(delta) > 10 * se)


# ----------------------------------------------------------------------------- events


def test_event_mask_finds_a_pothole_and_nothing_on_a_stationary_road():
    rng = np.random.default_rng(4)
    prof = iso8608.profile("C", 140.0, DX, rng, n_profiles=6)
    x = np.arange(prof.shape[1]) * DX
    pothole = np.where((x > 70.0) & (x < 70.8), -0.03, 0.0)
    road = vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)
    holed = vehicle.road_to_time(iso8608.taper(prof + pothole, DX, 5.0), DX, SPEED, DT)
    t_hole = 70.0 / SPEED
    for r, expect in ((road, 0), (holed, 1)):
        grid = filt.Grid({"a1": r}, DT, SPEED, warp=False)
        mask, found = filt.event_mask(grid, grid.Y["a1"])
        t = np.arange(r.shape[1]) * DT
        if expect:
            assert np.all(found >= 1)
            assert np.all(mask[:, np.abs(t - t_hole - 0.03) < 0.05] == 0.0)
            assert np.all(mask[:, t < t_hole - 0.5] == 1.0)
            assert np.all(mask[:, t > t_hole + 1.5] == 1.0)
        else:
            assert np.all(found == 0) and np.all(mask == 1.0)


def test_m1_shows_as_the_damping_of_the_wheel_hop():
    """docs/adaptive.md ("Why: the measurements behind the failures"): with k1/m1 and c1/m1 held, m1
    x 0.6 raises the deflection's response to the road by 4.4 dB at the wheel hop (10.4 Hz) and by
    less than 0.6 dB below 4 Hz, so m1 is read from the road's spectrum around the wheel hop.
    Checked on the equations of motion (state space), the paper's car."""
    car = vehicle.PAPER_CAR
    f = np.array([0.5, 1.0, 1.4, 2.0, 3.0, 3.9, 10.4])
    p, q = car.k1 / car.m1, car.c1 / car.m1
    db = {}
    for fac in (1.0, 0.6):
        m1 = fac * car.m1
        h = _state_space_response(m1, car.m2, p * m1, car.k2, q * m1, 0.0, f)["deflection"]
        db[fac] = 20 * np.log10(np.abs(h))
    rise = db[0.6] - db[1.0]
    assert rise[-1] == pytest.approx(4.4, abs=0.1)
    assert np.all(np.abs(rise[:-1]) < 0.6)


def test_event_mask_does_not_find_a_speed_hump():
    """A documented limitation (docs/estimators.md, docs/adaptive.md): a 5 cm, 3.7 m hump's
    slope energy lies near 0.27 cycles/m, below the detector's band, and it is not found
    even on the true road, where a 3 cm pothole is (the test above)."""
    from roadest import features

    rng = np.random.default_rng(7)
    prof = iso8608.profile("C", 140.0, DX, rng, n_profiles=6)
    hump = {"kind": "hump", "at_m": 70.0, "length_m": 3.7, "height_m": 0.05}
    r = vehicle.road_to_time(
        iso8608.taper(features.add_events(prof, DX, [hump]), DX, 5.0), DX, SPEED, DT
    )
    grid = filt.Grid({"a1": r}, DT, SPEED, warp=False)
    mask, found = filt.event_mask(grid, grid.Y["a1"])
    assert np.all(found == 0) and np.all(mask == 1.0)


# ----------------------------------------------------------------------------- estimator


def test_suspension_ratios_are_identified(far_off):
    _, _, true_car, _, info = far_off
    for name in ("k1", "c1"):
        ratio = info[name] / info["m1"]
        truth = getattr(true_car, name) / true_car.m1
        rel = np.abs(ratio / truth - 1.0)
        assert np.median(rel) < 0.02, name
        assert rel.max() < 0.05, name


def test_sprung_mass_is_identified_better_than_nominal(far_off):
    _, _, true_car, _, info = far_off
    rel = np.abs(info["m1"] / true_car.m1 - 1.0)
    assert np.median(rel) < 0.1  # the nominal guess is 40 % off on every sample
    assert rel.max() < 0.25


def test_road_error_well_below_nominal_wiener(far_off):
    observed, road, _, est, info = far_off
    err = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
    wiener = estimators.estimate("wiener", observed, DT, SPEED, NOMINAL)
    err_w = metrics.relative_error(road, wiener, DT, SPEED, margin_m=MARGIN)
    assert err.mean() < 0.15 * err_w.mean()
    assert np.all(err < err_w)
    assert err.mean() < 6.0
    assert not info["flag"].any()
    assert info["converged"].all()


def test_road_level_matches_the_iso_class(far_off):
    _, _, _, _, info = far_off
    # The road is drawn at class C's geometric mean; the fitted level must name class C.
    assert np.all(iso8608.classify(info["gd_n0"]) == "C")


def test_in_model_clean_error_is_pinned():
    """The paper's world (linear car, ISO w = 2, 1 kHz, clean), 60 % on m1, k1, c1: measured
    1.43 % mean and 2.90 % max on these 12 samples; the bounds are about three times that."""
    observed, road, _ = _recording(seed=21, off=0.6, snr_db=np.inf, n=12, length=140.0)
    est, info = estimators.estimate_with_info("adaptive", observed, DT, SPEED, NOMINAL)
    err = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
    assert err.mean() < 4.5
    assert err.max() < 9.0
    assert np.all(info["prior"] == 0)  # the ISO w = 2 prior is kept on ISO w = 2 roads
    assert np.all(info["events"] == 0) and np.all(info["damper_ratio"] == 1.0)


def test_waviness_is_fitted_and_reported():
    observed, road, _ = _recording(seed=13, off=0.4, snr_db=20.0, n=8, length=140.0, waviness=3.0)
    est, info = estimators.estimate_with_info("adaptive", observed, DT, SPEED, NOMINAL)
    assert np.all(np.abs(info["waviness"] - 3.0) < 0.25)
    err = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
    fixed = estimators.estimate("adaptive", observed, DT, SPEED, NOMINAL, prior="iso")
    err_iso = metrics.relative_error(road, fixed, DT, SPEED, margin_m=MARGIN)
    assert err.mean() < 0.5 * err_iso.mean()  # w = 2 would bias m1 on a w = 3 road


def test_asymmetric_damper_is_identified_and_removed():
    observed, road, true_car = _recording(
        seed=17, off=0.4, snr_db=9.5, n=8, length=140.0, damper_ratio=3.0
    )
    est, info = estimators.estimate_with_info("adaptive", observed, DT, SPEED, NOMINAL)
    lin = estimators.estimate("adaptive", observed, DT, SPEED, NOMINAL, asymmetry=False)
    err = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
    err_lin = metrics.relative_error(road, lin, DT, SPEED, margin_m=MARGIN)
    assert np.all(np.abs(info["damper_ratio"] / 3.0 - 1.0) < 0.2)
    c_mean = info["c1"] / true_car.c1
    assert np.all(np.abs(c_mean - info["m1"] / true_car.m1) < 0.05)  # c1/m1 road-free
    assert err.mean() < 0.4 * err_lin.mean()
    assert err.mean() < 8.0


def test_a_known_sprung_mass_is_kept_and_the_rest_identified():
    """m1_known: the car's m1 is the nominal one (a weighed vehicle), k1 and c1 are 40 % off;
    m1 stays the nominal, k1/m1 and c1/m1 are identified as without the option."""
    observed, road, true_car = _recording(seed=23, off=0.4, snr_db=20.0, n=8, length=140.0)
    true_car = true_car.replace(m1=np.full(8, NOMINAL.m1))
    clean = vehicle.simulate(true_car, road, DT).sensors()
    rng = np.random.default_rng(1)
    observed = {s: noise.add_noise(x, 20.0, rng) for s, x in clean.items()}
    est, info = estimators.estimate_with_info(
        "adaptive", observed, DT, SPEED, NOMINAL, m1_known=True
    )
    free, info_free = estimators.estimate_with_info("adaptive", observed, DT, SPEED, NOMINAL)
    np.testing.assert_allclose(info["m1"], NOMINAL.m1, rtol=1e-12)
    for name in ("k1", "c1"):
        rel = np.abs(info[name] / getattr(true_car, name) - 1.0)
        assert rel.max() < 0.05, name
    err = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
    err_free = metrics.relative_error(road, free, DT, SPEED, margin_m=MARGIN)
    assert err.mean() <= err_free.mean() + 0.05  # the right m1 can only help


def test_a1_only_degrades_gracefully():
    observed, road, _ = _recording(seed=11, off=0.4, snr_db=20.0, n=8)
    est, info = estimators.estimate_with_info(
        "adaptive", {"a1": observed["a1"]}, DT, SPEED, NOMINAL
    )
    assert np.all(np.isfinite(est))
    err = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
    err_w = metrics.relative_error(
        road,
        estimators.estimate("wiener", {"a1": observed["a1"]}, DT, SPEED, NOMINAL),
        DT,
        SPEED,
        margin_m=MARGIN,
    )
    assert np.median(err) < 0.5 * np.median(err_w)


def test_missing_required_sensor_raises():
    observed, _, _ = _recording(seed=3, off=0.2, snr_db=20.0, n=2)
    with pytest.raises(ValueError, match="a1"):
        estimators.estimate(
            "adaptive",
            {"a2": observed["a2"], "deflection": observed["deflection"]},
            DT,
            SPEED,
            NOMINAL,
        )


def test_truth_is_rejected():
    observed, road, _ = _recording(seed=3, off=0.2, snr_db=20.0, n=2)
    assert not estimators.is_oracle("adaptive")
    with pytest.raises(ValueError, match="blind"):
        estimators.estimate("adaptive", observed, DT, SPEED, NOMINAL, truth=road)


class _TruthTouched(AssertionError):
    pass


class _PoisonedTruth:
    """Stands for the true road: any use but an identity test (``is None``) raises."""

    def _touch(self, *args, **kwargs):
        raise _TruthTouched("a blind estimator read the true road")

    __array__ = __getitem__ = __len__ = __iter__ = __float__ = __bool__ = _touch
    __add__ = __radd__ = __sub__ = __rsub__ = __mul__ = __rmul__ = __truediv__ = _touch

    def __getattr__(self, name):
        self._touch()


@pytest.mark.parametrize(
    "name",  # (calibrated needs the study's reference drives: tests/test_realcar.py)
    [n for n in estimators.NAMES if not (estimators.is_oracle(n) or estimators.get(n).reference)],
)
def test_blind_estimators_never_read_the_truth(name):
    """Every blind estimator's function, called past the registry's check with a stand-in
    for the true road that raises on any use, either refuses it (ValueError naming it blind)
    or returns bit for bit what it returns without it; and the registry refuses a truth."""
    observed, road, _ = _recording(seed=5, off=0.3, snr_db=15.0, n=2, length=60.0)
    est = estimators.get(name)
    obs = {s: x for s, x in observed.items() if s in est.uses}
    with pytest.raises(ValueError, match="blind"):
        estimators.estimate(name, obs, DT, SPEED, NOMINAL, truth=road)
    first = est.func(obs, DT, SPEED, NOMINAL, None)
    try:
        again = est.func(obs, DT, SPEED, NOMINAL, _PoisonedTruth())
    except ValueError as exc:
        assert "blind" in str(exc)
        return
    np.testing.assert_array_equal(first[0], again[0])
    for k in first[1]:
        np.testing.assert_array_equal(first[1][k], again[1][k])


def test_a_100_hz_logger_reads_a2_noise_from_the_kinematic_null():
    """At 100 Hz the top band (25-47.5 Hz) still holds wheel-hop response in a2; its noise is
    then read from a1 - a2 = d'' (the known noise of the recording is the reference). The
    estimator runs on such a recording (lower rate, no bilinear warp)."""
    rng = np.random.default_rng(6)
    prof = iso8608.profile("C", 140.0, DX, rng, n_profiles=4)
    road = vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)
    from scipy import signal as sps

    sos = sps.butter(4, 40.0, fs=1.0 / DT, output="sos")
    clean = {
        k: sps.sosfiltfilt(sos, v, axis=-1)[:, ::10]
        for k, v in vehicle.simulate(NOMINAL, road, DT).sensors().items()
    }
    sigma = {k: noise.noise_std(v, 9.5) for k, v in clean.items()}
    obs = {k: v + sigma[k][:, None] * rng.standard_normal(v.shape) for k, v in clean.items()}
    dt = 10 * DT
    Z, f = ident.spectra(obs, dt)
    fit = (f > 0.3) & (f < 25.0)
    N = ident.noise_psds(obs, Z, f, dt, SPEED, fit)
    top = ident.top_band_noise(Z["a2"], f, dt)
    truth = 2 * dt * sigma["a2"] ** 2
    assert np.all(top > 1.5 * truth)  # the top band is not noise only
    np.testing.assert_allclose(N["a2"] / truth, 1.0, atol=0.3)  # measured: 0.82 to 1.13
    est, info = estimators.estimate_with_info("adaptive", obs, dt, SPEED, NOMINAL)
    err = metrics.relative_error(road[:, ::10], est, dt, SPEED, margin_m=MARGIN)
    assert np.all(np.isfinite(est)) and err.mean() < 20.0


def test_no_nan_leaves_it_and_degenerate_input_is_flagged():
    n = 4000
    rng = np.random.default_rng(5)
    cases = [
        {"a1": np.zeros((2, n))},
        {"a1": np.zeros((2, n)), "a2": np.zeros((2, n)), "deflection": np.zeros((2, n))},
        {"a1": rng.standard_normal((2, n)), "deflection": np.zeros((2, n))},
    ]
    for observed in cases:
        est, info = estimators.estimate_with_info("adaptive", observed, DT, SPEED, NOMINAL)
        assert np.all(np.isfinite(est))
        assert info["flag"].all()
        assert all(np.all(np.isfinite(info[k])) for k in ("m1", "k1", "c1", "gd_n0"))


def test_one_dimensional_input_and_batches_agree():
    observed, _, _ = _recording(seed=9, off=0.3, snr_db=20.0, n=3)
    whole = estimators.estimate("adaptive", observed, DT, SPEED, NOMINAL, batch=3)
    split = estimators.estimate("adaptive", observed, DT, SPEED, NOMINAL, batch=1)
    single = estimators.estimate(
        "adaptive", {s: x[1] for s, x in observed.items()}, DT, SPEED, NOMINAL
    )
    np.testing.assert_allclose(split, whole, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(single, whole[1], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    "option, value", [("batch", 0), ("iters", 0), ("batch", 2.5), ("prior", "flat")]
)
def test_bad_options_raise(option, value):
    observed, _, _ = _recording(seed=3, off=0.2, snr_db=20.0, n=1)
    with pytest.raises(ValueError, match=option):
        estimators.estimate("adaptive", observed, DT, SPEED, NOMINAL, **{option: value})


def test_a_100_hz_logger_at_9_5_db_is_beyond_the_realism_target():
    """The realism target (mean <= 6 %, docs/adaptive.md) for a 100 Hz logger at 9.5 dB per
    sensor is below what the true car gives, and ``adaptive`` is near that bound
    (docs/adaptive.md, Table 9).

    ORACLE reference, not an estimator, and none of adaptive's code:
    :func:`roadest.estimators.wiener.oracle_bound`, the multichannel Wiener filter with each
    sample's true m1, k1, c1, the true road spectrum (class C's Gd(n0), w = 2), the true
    white-noise PSDs (2 dt sigma^2, sigma from the SNR against each recorded signal's own
    power) and the logger's anti-alias filter. The study's cell: 140 m runs at 15 m/s, m1,
    k1, c1 uniform within +-60 %.
    """
    from roadest import logger_model
    from roadest.estimators import wiener
    from roadest.study import conditions

    rng = np.random.default_rng(12)
    n, length, snr = 40, 140.0, 9.5
    prof = iso8608.taper(iso8608.profile("C", length, DX, rng, n_profiles=n), DX, 5.0)
    u = rng.uniform(-0.6, 0.6, size=(3, n))
    car = NOMINAL.replace(
        m1=NOMINAL.m1 * (1 + u[0]), k1=NOMINAL.k1 * (1 + u[1]), c1=NOMINAL.c1 * (1 + u[2]),
        m2=np.full(n, NOMINAL.m2), k2=np.full(n, NOMINAL.k2),
    )  # fmt: skip
    clean = vehicle.simulate(car, vehicle.road_to_time(prof, DX, SPEED, DT), DT).sensors()
    recorded, dt = logger_model.record(clean, DT, rate_hz=100.0)
    obs = {k: noise.add_noise(v, snr, rng) for k, v in recorded.items()}
    true = conditions.recorded_road(prof, DX, SPEED, DT, dt)
    N = {k: 2 * dt * noise.noise_std(v, snr) ** 2 for k, v in recorded.items()}
    road = wiener.oracle_bound(
        obs, dt, SPEED, car, iso8608.GD_N0["C"], N,
        gain=lambda f: logger_model.antialias_response(f, DT, 100.0),
    )  # fmt: skip
    bound = metrics.relative_error(true, road, dt, SPEED, margin_m=MARGIN)
    est = estimators.estimate("adaptive", obs, dt, SPEED, NOMINAL)
    err = metrics.relative_error(true, est, dt, SPEED, margin_m=MARGIN)
    assert bound.mean() > 6.0  # the target is out of reach (measured 10.69)
    # adaptive is near the floor and not below it (measured 11.21, 0.52 above)
    assert bound.mean() < err.mean() < bound.mean() + 1.5


def test_a_1_to_3_damper_sinks_the_body_and_its_noise_hides_the_road():
    """Why the damper 1:3 cell's worst samples stay over 12 % (docs/adaptive.md, Table 9).

    ORACLE reference, not an estimator: the multichannel Wiener filter with the true car, the
    true road prior and noise PSDs, and the damper's true internal force (``delta |d'|`` from
    the clean deflection, delta = (c_r - c_c) / (2 m1)) removed. On nearly clean data (60 dB)
    it rebuilds the road within about 2 % (the rate is the clean deflection's finite
    difference). A light, soft, heavily damped body (the default study's worst sample: m1,
    k1, c1 x 0.44, 0.42, 1.41) sinks under the 1:3 damper, so the deflection's mean makes
    most of the mean square the SNR is taken against, and at 9.5 dB the same oracle is
    several times worse than with a symmetric damper on the same car.
    """
    rng = np.random.default_rng(5)
    n = 10
    prof = iso8608.taper(iso8608.profile("C", 140.0, DX, rng, n_profiles=n), DX, 5.0)
    road = vehicle.road_to_time(prof, DX, SPEED, DT)
    grid_err, dc_share = {}, {}
    for ratio in (1.0, 3.0):
        car = NOMINAL.replace(
            m1=np.full(n, 0.44 * NOMINAL.m1), k1=np.full(n, 0.42 * NOMINAL.k1),
            c1=np.full(n, 1.41 * NOMINAL.c1), m2=np.full(n, NOMINAL.m2),
            k2=np.full(n, NOMINAL.k2), damper_ratio=ratio,
        )  # fmt: skip
        clean = vehicle.simulate(car, road, DT).sensors()
        d = clean["deflection"]
        dc_share[ratio] = np.median(d.mean(-1) ** 2 / np.mean(d**2, -1))
        force = (car.c1 * (ratio - 1) / (ratio + 1) / car.m1)[:, None] * np.abs(
            np.gradient(d, DT, axis=-1)
        )
        beta = np.tile([np.log(iso8608.GD_N0["C"])], (n, 1))
        for snr in (60.0, 9.5):
            obs = {k: noise.add_noise(v, snr, rng) for k, v in clean.items()}
            N = {k: 2 * DT * 10 ** (-snr / 10) * np.mean(v**2, -1) for k, v in clean.items()}
            grid = filt.Grid(obs, DT, SPEED, warp=False)
            R, _ = filt.posterior(
                grid, N, car.m1, car.k1 / car.m1, car.c1 / car.m1, NOMINAL.m2, NOMINAL.k2, 0.0,
                beta, "iso", grid.spectrum(force),
            )  # fmt: skip
            grid_err[ratio, snr] = metrics.relative_error(road, grid.series(R), DT, SPEED).mean()
    assert grid_err[1.0, 60.0] < 2.0 and grid_err[3.0, 60.0] < 3.0  # measured 0.9, 2.3
    assert dc_share[1.0] < 0.01 and dc_share[3.0] > 0.5  # the body sinks: measured 0.88
    assert grid_err[3.0, 9.5] > 2.0 * grid_err[1.0, 9.5]  # measured 12.4 against 4.2


# ----------------------------------------------------------------------------- physical ranges


def _bent_road(n, length, rng, w_low=1.3, w_high=5.6, n_break=0.3, gd=256e-6):
    """A road whose spectrum bends (not ISO 8608's): class C's level at 0.1 cycles/m, waviness
    1.3 below ``n_break`` cycles/m and 5.6 above (like a measured profile's); white noise
    shaped in the frequency domain, on the time grid at SPEED."""
    m = int(round(length / DX))
    nu = np.fft.rfftfreq(2 * m, DX)
    S = np.zeros_like(nu)
    k = nu > 0.011
    low = gd * (nu[k] / 0.1) ** -w_low
    high = gd * (n_break / 0.1) ** -w_low * (nu[k] / n_break) ** -w_high
    S[k] = np.where(nu[k] < n_break, low, high)
    c = rng.standard_normal((n, nu.size)) + 1j * rng.standard_normal((n, nu.size))
    prof = np.fft.irfft(c * np.sqrt(S / (2 * m * DX) / 2) * 2 * m, n=2 * m, axis=-1)[:, :m]
    return vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)


def _drive(road, car, snr_db, rng, sensors=("a1", "a2", "deflection")):
    n = road.shape[0]
    cars = car.replace(m1=np.full(n, car.m1), m2=np.full(n, car.m2))
    clean = vehicle.simulate(cars, road, DT).sensors()
    return {s: noise.add_noise(clean[s], snr_db, rng) for s in sensors}


@pytest.fixture(scope="module")
def bent():
    """The nominal car (the truth) on 8 bent-spectrum roads of 140 m, 9.5 dB, three sensors."""
    rng = np.random.default_rng(1)
    road = _bent_road(8, 140.0, rng)
    return road, _drive(road, NOMINAL, 9.5, rng)


def test_a_search_that_ends_on_a_physical_bound_falls_back_to_the_nominal_car(bent):
    """a1 alone on a bent road: the spectrum's bend reads as a light car (m1 0.38 to 0.5 of
    the truth, measured), so with m1 confined to 0.6-2 times nominal the search ends on the
    bound; that is reported and, a1 being the only sensor, the whole nominal car (here the
    true one) is used. References: the closed-form body frequency and damping ratio inside
    roadest.vehicle.PHYSICAL_RANGES for every car, and the Wiener inversion of a1 with the
    true car for the fallback's road."""
    road, obs = bent
    a1 = {"a1": obs["a1"]}
    ranges = {"m1_over_nominal": (0.6, 2.0)}
    est, info = estimators.estimate_with_info("adaptive", a1, DT, SPEED, NOMINAL, ranges=ranges)
    _, info_free = estimators.estimate_with_info("adaptive", a1, DT, SPEED, NOMINAL)
    for i in (info, info_free):
        m1, k1, c1 = i["m1"], i["k1"], i["c1"]
        f_body = np.sqrt(k1 / m1) / (2 * np.pi)
        zeta = c1 / (2 * np.sqrt(k1 * m1))
        np.testing.assert_allclose(i["body_frequency_hz"], f_body, rtol=1e-12)
        np.testing.assert_allclose(i["damping_ratio"], zeta, rtol=1e-12)
        for name, x in (("body_frequency_hz", f_body), ("damping_ratio", zeta)):
            lo, hi = vehicle.PHYSICAL_RANGES[name]
            assert np.all((x >= lo * (1 - 1e-9)) & (x <= hi * (1 + 1e-9))), name
        lo, hi = vehicle.PHYSICAL_RANGES["m1_over_nominal"]
        assert np.all((m1 >= lo * NOMINAL.m1 * (1 - 1e-9)) & (m1 <= hi * NOMINAL.m1 * (1 + 1e-9)))
        assert not np.any(i["at_bound"] & (i["fallback"] == ""))
    hit = info["at_bound"]
    assert hit.sum() >= 6  # measured: 8 of 8
    for b, fb in zip(info["bound"][hit], info["fallback"][hit]):
        assert "m1 low" in b and fb == "m1, body_frequency, damping_ratio"
    for name in ("m1", "k1", "c1"):
        np.testing.assert_allclose(info[name][hit], getattr(NOMINAL, name), rtol=1e-9)
    assert np.all(info["held"][hit] == 7)
    err = metrics.relative_error(road, est, DT, SPEED, margin_m=MARGIN)
    ref = metrics.relative_error(
        road, estimators.estimate("wiener", a1, DT, SPEED, NOMINAL), DT, SPEED, margin_m=MARGIN
    )
    assert err[hit].mean() < ref[hit].mean() + 1.0  # measured: 5.57 against 5.56 %


def test_the_car_prior_keeps_a_known_car_where_a_bent_road_misleads(bent):
    """Three sensors, the nominal car being the true one, on the bent road: the default
    (weak) prior lets the bend pull m1 to 0.52-0.71 of the truth (13.9 % mean error, measured);
    the user's m1 known to 5 % keeps it at 0.89-0.94 and the road within a point of the Wiener
    inversion with the true car (4.2 against 5.6 %, measured)."""
    road, obs = bent
    ref = metrics.relative_error(
        road, estimators.estimate("wiener", obs, DT, SPEED, NOMINAL), DT, SPEED, margin_m=MARGIN
    )
    weak, info_weak = estimators.estimate_with_info("adaptive", obs, DT, SPEED, NOMINAL)
    known, info = estimators.estimate_with_info(
        "adaptive", obs, DT, SPEED, NOMINAL, car_prior={"m1": 0.05}
    )
    err_weak = metrics.relative_error(road, weak, DT, SPEED, margin_m=MARGIN)
    err = metrics.relative_error(road, known, DT, SPEED, margin_m=MARGIN)
    assert np.median(info_weak["m1"]) < 0.8 * NOMINAL.m1  # the failure the prior mends
    np.testing.assert_allclose(info["m1"], NOMINAL.m1, rtol=0.15)  # measured: 6 to 11 % low
    assert err.mean() < ref.mean() + 1.0 < err_weak.mean()


def _twin_signals(ri, road, twin_values):
    """The nominal car's clean signals on ``road`` and the twin's on its twin road."""
    keys = ("m1", "k1", "c1", "m2", "k2", "c2")
    n = road.shape[0]
    cars = {k: np.full(n, getattr(NOMINAL, k)) for k in keys}
    twins = {**cars, **{k: np.full(n, v) for k, v in twin_values.items()}}
    twin = ri.twin_road(road, SPEED * DT, SPEED, cars, twins)
    clean = vehicle.simulate(NOMINAL.replace(m1=cars["m1"]), road, DT).sensors()
    clean_twin = vehicle.simulate(NOMINAL.replace(**twins), twin, DT).sensors()
    rel = {
        s: np.linalg.norm(clean_twin[s] - clean[s], axis=-1) / np.linalg.norm(clean[s], axis=-1)
        for s in clean
    }
    return twin, rel


def test_one_speed_cannot_tell_the_bent_road_from_its_twin(bent):
    """The twin car (m1, k1, c1 0.6 times the truth's) on the twin road records what the true
    car records on the bent road: checked with roadest's own integrator against the closed
    form of experiments/real_identification.py (the bench's RK4 gives 7e-5 on 48 roads).
    One estimate serves both roads, so its errors on the two are bounded below by the pair's
    distance (the triangle inequality), above the 6 % target; ``adaptive`` returns the
    twin's road."""
    ri = experiment("real_identification")
    road, obs = bent
    twin, rel = _twin_signals(ri, road, {k: 0.6 * getattr(NOMINAL, k) for k in ("m1", "k1", "c1")})
    for s in ("a1", "a2", "deflection"):
        assert np.all(rel[s] < 1e-3), s  # measured 4e-4 (a2)
    bound = ri.pair_bound(road, twin, DT, SPEED)
    assert bound.mean() > 6.0  # measured 6.55 (the bench's 48 roads: 6.58)
    est = estimators.estimate("adaptive", obs, DT, SPEED, NOMINAL)
    e_bent, e_twin = (
        metrics.relative_error(r, est, DT, SPEED, margin_m=MARGIN) for r in (road, twin)
    )
    assert np.all(np.maximum(e_bent, e_twin) >= bound - 1e-9)
    assert e_twin.mean() < 6.0 < 10.0 < e_bent.mean()  # measured 3.3 and 13.9 (48: 3.6, 12.9)


def test_with_a1_alone_a_car_of_another_body_frequency_has_a_twin(bent):
    """a1 alone: a car with a stiffer spring and a softer damper (body frequency 1.93 against
    1.58 Hz, damping ratio 0.26 against 0.45, both within the physical ranges) records the
    nominal car's a1 on its twin road, while its wheel (a2) moves otherwise; roadest's
    integrator against the closed form."""
    ri = experiment("real_identification")
    road, _ = bent
    _, rel = _twin_signals(ri, road, {"k1": 1.5 * NOMINAL.k1, "c1": 0.7 * NOMINAL.c1})
    assert np.all(rel["a1"] < 1e-3)  # measured 9e-5
    assert np.all(rel["a2"] > 0.1)  # measured 0.42


def test_a_wrong_prior_pulls_only_as_far_as_its_uncertainty_allows():
    """An ISO road (the model's), the true m1 1.5 times the nominal, k1 and c1 nominal: with a
    wrong prior (the nominal m1) of large uncertainty, the default factor 2 or none at all,
    m1 is the truth's within 15 % (measured: 3 to 9 % low, the scatter of 140 m runs of a
    Gaussian road) and the default moves it by 0.6 % at most; with the same wrong value
    claimed to 3 %, the prior wins and m1 stays within 15 % of the nominal (measured 3 %)."""
    rng = np.random.default_rng(4)
    prof = iso8608.profile("C", 140.0, DX, rng, n_profiles=6)
    road = vehicle.road_to_time(iso8608.taper(prof, DX, 5.0), DX, SPEED, DT)
    true = NOMINAL.replace(m1=1.5 * NOMINAL.m1)
    obs = _drive(road, true, 20.0, rng)
    m1 = {}
    for label, prior in (("none", {"m1": np.inf}), ("default", None), ("tight", {"m1": 0.03})):
        _, info = estimators.estimate_with_info(
            "adaptive", obs, DT, SPEED, NOMINAL, car_prior=prior
        )
        m1[label] = info["m1"]
    np.testing.assert_allclose(m1["none"], true.m1, rtol=0.15)
    np.testing.assert_allclose(m1["default"], true.m1, rtol=0.15)
    np.testing.assert_allclose(m1["default"], m1["none"], rtol=0.02)
    assert np.all(m1["tight"] < 1.15 * NOMINAL.m1)


def test_prior_from_car_fields_reads_the_uncertainty_keys_and_rejects_bad_ones():
    fields = {"m1": 372, "k1": 36540, "m1_uncertainty_pct": 15, "k1_uncertainty_pct": 30}
    assert adaptive_mod.prior_from_car_fields(fields) == {"m1": 0.15, "k1": 0.30}
    assert adaptive_mod.prior_from_car_fields({"m1": 372}) == {}
    with pytest.raises(ValueError, match="c1_uncertainty_pct must be a number > 0"):
        adaptive_mod.prior_from_car_fields({"c1_uncertainty_pct": -5})
    obs = {"a1": np.random.default_rng(0).standard_normal((1, 4000))}
    with pytest.raises(ValueError, match="car_prior keys must be among"):
        estimators.estimate("adaptive", obs, DT, SPEED, NOMINAL, car_prior={"m2": 0.1})
    with pytest.raises(ValueError, match="damping_ratio = 0.448 is outside"):
        estimators.estimate(
            "adaptive", obs, DT, SPEED, NOMINAL, ranges={"damping_ratio": (0.1, 0.4)}
        )


@pytest.mark.parametrize(
    ("sensors", "measured"),
    [(("a1", "a2", "deflection"), (5.7, 4.2)), (("a1",), (9.3, 4.2))],
)
def test_the_stated_uncertainty_of_m1_covers_its_scatter(sensors, measured):
    """The identified m1's relative standard deviation (``m1_sd_pct``, the Cramer-Rao bound of
    the likelihood with its car prior) against the independent reference, the scatter of m1
    over 12 runs of one car +-60 % off on roads of their own (9.5 dB): it is not below it and
    at most 5 times it (measured: median sd / rms error, %, in ``measured``)."""
    rng = np.random.default_rng(1)
    dt, dx, v, n = 1e-3, 0.05, 15.0, 12
    nominal = vehicle.PAPER_CAR
    u = rng.uniform(-0.6, 0.6, (3, n))
    car = nominal.replace(
        m1=nominal.m1 * (1 + u[0]), k1=nominal.k1 * (1 + u[1]), c1=nominal.c1 * (1 + u[2])
    )
    roads = vehicle.road_to_time(iso8608.profile("C", 300.0, dx, rng, n_profiles=n), dx, v, dt)
    clean = vehicle.simulate(car, roads, dt).sensors()
    obs = {s: noise.add_noise(clean[s], 9.5, rng) for s in sensors}
    _, info = estimators.estimate_with_info("adaptive", obs, dt, v, nominal)
    rms = 100 * np.sqrt(np.mean(np.log(info["m1"] / car.m1) ** 2))
    sd = np.median(info["m1_sd_pct"])
    print(sensors, round(sd, 1), round(rms, 1))
    assert rms <= sd <= 5 * rms
