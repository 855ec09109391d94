"""Estimators wiener, kalman, ica and ica_oracle: known answers, the accuracy bars of
docs/estimators.md, batch behaviour and failure handling. References are closed forms, scipy, or the
true road."""

import warnings

import numpy as np
import pytest
import scipy.fft
import scipy.linalg
import scipy.signal

from roadest import estimators, iso8608, metrics, noise, vehicle
from roadest import spectral as _spectral
from roadest.estimators import ica as ica_mod
from roadest.estimators import kalman as kalman_mod

CAR = vehicle.PAPER_CAR
DT = 1e-3
SPEED = 15.0
DX = 0.05


def _batch(n_samples, length, seed, snr_db=np.inf, road_class="C"):
    rng = np.random.default_rng(seed)
    prof = iso8608.taper(
        iso8608.profile(road_class, length, DX, rng, n_profiles=n_samples), DX, 5.0
    )
    road = vehicle.road_to_time(prof, DX, SPEED, DT)
    resp = vehicle.simulate(CAR, road, DT)
    observed = {k: noise.add_noise(v, snr_db, rng) for k, v in resp.sensors().items()}
    return road, observed, resp


@pytest.fixture(scope="module")
def class_c():
    """20 class C runs of 140 m at 15 m/s, nominal vehicle: clean and at 9.5 dB."""
    road, clean, _ = _batch(20, 140.0, seed=11)
    rng = np.random.default_rng(12)
    noisy = {k: noise.add_noise(v, 9.5, rng) for k, v in clean.items()}
    return road, clean, noisy


def _sinusoid_case(n_cyc=0.2, amp=0.01, length=100.0):
    """One in-band sinusoid (wavelength 1/n_cyc m), started smoothly from zero."""
    x = np.arange(iso8608.n_points(length, DX)) * DX
    prof = iso8608.taper(amp * np.sin(2 * np.pi * n_cyc * x), DX, 5.0)
    road = vehicle.road_to_time(prof, DX, SPEED, DT)
    return road, vehicle.simulate(CAR, road, DT).sensors()


def test_registry_labels_the_oracle():
    assert {"wiener", "kalman", "ica", "ica_oracle"} <= set(estimators.NAMES)
    assert estimators.is_oracle("ica_oracle")
    assert not any(estimators.is_oracle(n) for n in ("wiener", "kalman", "ica"))
    for name in ("wiener", "kalman", "ica", "ica_oracle"):
        assert estimators.get(name).sensors == ("a1",)
        assert estimators.get(name).uses == ("a1",)  # the workflow loads nothing else for them
    assert estimators.get("adaptive").uses == ("a1", "a2", "deflection")
    with pytest.raises(ValueError, match="unknown sensor"):
        estimators.register("bad_optional", sensors=("a1",), optional=("speedometer",))
    assert "bad_optional" not in estimators.NAMES


def test_missing_sensor_and_truth_rules():
    road, obs = _sinusoid_case(length=40.0)
    with pytest.raises(ValueError, match="a1"):
        estimators.estimate("wiener", {"a2": obs["a2"]}, DT, SPEED, CAR)
    with pytest.raises(ValueError, match="oracle"):
        estimators.estimate("ica_oracle", {"a1": obs["a1"]}, DT, SPEED, CAR)
    with pytest.raises(ValueError, match="blind"):
        estimators.estimate("ica", {"a1": obs["a1"]}, DT, SPEED, CAR, truth=road)


# --- shared spectral model -------------------------------------------------------------


def test_warped_response_is_the_bilinear_discretisation():
    # Reference: scipy's bilinear (Tustin) discretisation of the state-space model.
    A, B, C, D = vehicle.state_space(CAR)
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C[:1], D[:1]), DT, method="bilinear")
    f = np.linspace(0.1, 200.0, 300)
    _, h = scipy.signal.dfreqresp(scipy.signal.dlti(Ad, Bd, Cd, Dd, dt=DT), w=2 * np.pi * f * DT)
    ours = _spectral.response(CAR, f, DT, "a1", warp=True)
    np.testing.assert_allclose(ours, np.ravel(h), rtol=1e-6)


def test_noise_floor_of_white_noise():
    rng = np.random.default_rng(3)
    sigma = np.array([0.3, 2.0])
    x = sigma[:, None] * rng.standard_normal((2, 20000))
    xe, nfft = _spectral.extend(x)
    f = _spectral.frequencies(nfft, DT)
    _, P = _spectral.periodogram(xe, DT, nfft)
    np.testing.assert_allclose(_spectral.noise_floor(P, f, DT), 2 * sigma**2 * DT, rtol=0.05)


# --- wiener ------------------------------------------------------------------------------


def test_wiener_clean_nominal_class_c(class_c):
    road, clean, _ = class_c
    est = estimators.estimate("wiener", {"a1": clean["a1"]}, DT, SPEED, CAR)
    assert est.shape == road.shape
    assert metrics.relative_error(road, est, DT, SPEED).mean() <= 0.3  # measured 0.091


def test_wiener_at_9_5_db(class_c):
    road, _, noisy = class_c
    est, info = estimators.estimate_with_info("wiener", {"a1": noisy["a1"]}, DT, SPEED, CAR)
    # measured 5.90 % (the README: 5.7 % at 9.5 dB on other samples)
    assert 5.0 <= metrics.relative_error(road, est, DT, SPEED).mean() <= 6.5
    assert not info["flag"].any() and info["converged"].all()


def test_wiener_estimates_noise_and_level_from_the_data():
    road, clean, _ = _batch(10, 140.0, seed=21)
    rng = np.random.default_rng(22)
    a1 = noise.add_noise(clean["a1"], 9.5, rng)
    _, info = estimators.estimate_with_info("wiener", {"a1": a1}, DT, SPEED, CAR)
    np.testing.assert_allclose(info["noise_std"], noise.noise_std(clean["a1"], 9.5), rtol=0.05)
    # The fitted level follows the true road's own level (Welch fit of the profile).
    g_true = iso8608.fit_gd_n0(road, SPEED * DT)
    np.testing.assert_allclose(info["gd_n0"], g_true, rtol=0.3)


def test_wiener_sinusoid_known_answer():
    road, obs = _sinusoid_case()
    est = estimators.estimate("wiener", {"a1": obs["a1"]}, DT, SPEED, CAR)
    assert metrics.relative_error(road, est, DT, SPEED) < 0.25  # measured 0.070
    assert metrics.correlation(road, est, DT, SPEED) > 0.9999


# --- kalman ------------------------------------------------------------------------------


def test_road_model_has_the_iso_variance():
    # Stationary road variance of the OU road state: integral of Gd n0^2 / (n^2 + n00^2)
    # over n in (0, inf) = Gd n0^2 pi / (2 n00).
    gd, n00 = 2.56e-4, 0.011
    Phi, Q1, _ = kalman_mod.road_model(CAR, DT, SPEED, n00)
    var = scipy.linalg.solve_discrete_lyapunov(Phi[4:, 4:], gd * Q1[4:, 4:])[0, 0]
    assert var == pytest.approx(gd * iso8608.N0**2 * np.pi / (2 * n00), rel=1e-3)


def test_doubling_solves_the_riccati_equation():
    Phi, Q1, C = kalman_mod.road_model(CAR, DT, SPEED)
    Q = 2.56e-4 * Q1
    R = np.array([0.1, 1e-3, 1e-8])
    P = kalman_mod.solve_dare(Phi, np.broadcast_to(Q, (3, 5, 5)).copy(), C, R)
    # Where scipy's QZ solver works, the two agree.
    for i in (0, 1):
        ref = scipy.linalg.solve_discrete_are(Phi.T, C[:, None], Q, np.array([[R[i]]]))
        np.testing.assert_allclose(P[i], ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())
    # Everywhere, including where scipy fails (R = 1e-8), the DARE residual is tiny.
    for i in range(3):
        p = P[i]
        pc = p @ C
        res = Phi @ (p - np.outer(pc, pc) / (C @ pc + R[i])) @ Phi.T + Q - p
        assert np.abs(res).max() < 1e-7 * np.abs(p).max()


def test_kalman_within_a_third_of_a_point_of_wiener(class_c):
    road, _, noisy = class_c
    ew = metrics.relative_error(
        road, estimators.estimate("wiener", {"a1": noisy["a1"]}, DT, SPEED, CAR), DT, SPEED
    )
    est, info = estimators.estimate_with_info("kalman", {"a1": noisy["a1"]}, DT, SPEED, CAR)
    ek = metrics.relative_error(road, est, DT, SPEED)
    assert np.all(np.abs(ek - ew) <= 0.35)  # measured 0.112 point at most
    assert 5.0 <= ek.mean() <= 6.5  # measured 5.89
    assert not info["flag"].any()


def test_kalman_chunks_do_not_change_the_answer(class_c):
    road, _, noisy = class_c
    a = estimators.estimate("kalman", {"a1": noisy["a1"][:5]}, DT, SPEED, CAR)
    b = estimators.estimate("kalman", {"a1": noisy["a1"][:5]}, DT, SPEED, CAR, chunk=2)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(a).max())


def test_kalman_sinusoid_known_answer():
    road, obs = _sinusoid_case()
    est = estimators.estimate("kalman", {"a1": obs["a1"]}, DT, SPEED, CAR)
    assert metrics.relative_error(road, est, DT, SPEED) < 0.03  # measured 0.0088


# --- ica and ica_oracle -------------------------------------------------------------------


def test_ica_sinusoid_known_answer():
    # Two embedded channels of one sinusoid span only sin and cos at its frequency, so every
    # ICA source is a sinusoid at the road frequency; with the least-squares scale its error
    # is 100 sqrt(1 - rho^2), rho its correlation with the road.
    road, obs = _sinusoid_case()
    f0 = 0.2 * SPEED
    for name in ("ica_oracle", "ica"):
        truth = road if name == "ica_oracle" else None
        est, info = estimators.estimate_with_info(
            name, {"a1": obs["a1"]}, DT, SPEED, CAR, truth, channels=2
        )
        assert np.all(np.isfinite(est)) and est.shape == road.shape
        f, p = scipy.signal.periodogram(est, fs=1 / DT, window="hann")
        assert p[np.abs(f - f0) <= 0.3].sum() >= 0.98 * p.sum(), name
        if name == "ica_oracle":
            rho = metrics.correlation(road, est, DT, SPEED)
            assert rho > 0  # the sign is fixed by the truth
            assert metrics.relative_error(road, est, DT, SPEED) == pytest.approx(
                100 * np.sqrt(1 - rho**2), abs=1.0
            )
            oracle_error = metrics.relative_error(road, est, DT, SPEED)
        else:
            # The blind reference (wiener) is nearly exact here, so it picks like the oracle.
            assert metrics.relative_error(road, est, DT, SPEED) == pytest.approx(
                oracle_error, abs=1.0
            )


@pytest.fixture(scope="module")
def short_batch():
    """500 short runs (30 m at 15 m/s), class C, 9.5 dB."""
    road, obs, _ = _batch(500, 30.0, seed=31, snr_db=9.5)
    return road, obs


@pytest.mark.heavy
@pytest.mark.parametrize("name", ["ica", "ica_oracle"])
def test_ica_runs_on_500_samples(short_batch, name):
    road, obs = short_batch
    truth = road if name == "ica_oracle" else None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing may escape
        est, info = estimators.estimate_with_info(name, {"a1": obs["a1"]}, DT, SPEED, CAR, truth)
    assert est.shape == road.shape and np.all(np.isfinite(est))
    assert info["converged"].shape == (500,) and info["converged"].dtype == bool
    assert np.array_equal(info["flag"], ~info["converged"])
    assert np.all(info["n_iter"][info["converged"]] < 50)
    assert np.all((info["component"] >= 0) & (info["component"] < 4))


def test_ica_oracle_reuses_icas_fits(short_batch):
    """The workflow hands ica's FastICA fits to ica_oracle: the same result as fitting again."""
    from sklearn.decomposition import FastICA

    road, obs = short_batch
    a1, truth = obs["a1"][:130], road[:130]  # more than two registry chunks
    _, info = estimators.estimate_with_info("ica", {"a1": a1}, DT, SPEED, CAR)
    own, own_info = estimators.estimate_with_info("ica_oracle", {"a1": a1}, DT, SPEED, CAR, truth)
    reused, reused_info = estimators.estimate_with_info(
        "ica_oracle", {"a1": a1}, DT, SPEED, CAR, truth, fit=info
    )
    np.testing.assert_array_equal(reused, own)
    for key in own_info:
        np.testing.assert_array_equal(reused_info[key], own_info[key], err_msg=key)
    # The stored unmixing is scikit-learn's: its transform gives the same sources.
    fit = ica_mod.fit_from_info(info)
    X = ica_mod.embed(a1[7] - a1[7].mean(), 4, int(round(0.05 / DT)))
    ref = FastICA(
        n_components=4, whiten="unit-variance", whiten_solver="eigh", max_iter=50, random_state=0
    ).fit(X[::16])
    np.testing.assert_allclose(
        (X - fit["center"][7]) @ fit["unmix"][7].T, ref.transform(X), rtol=1e-10, atol=1e-12
    )
    with pytest.raises(ValueError, match="no stored fit"):
        estimators.estimate("wiener", {"a1": a1}, DT, SPEED, CAR, fit=info)
    with pytest.raises(ValueError, match="one row per sample"):
        estimators.estimate("ica_oracle", {"a1": a1[:5]}, DT, SPEED, CAR, truth[:5], fit=info)
    with pytest.raises(ValueError, match="domain='time'"):
        estimators.estimate(
            "ica_oracle",
            {"a1": a1[:5]},
            DT,
            SPEED,
            CAR,
            truth[:5],
            fit={k: v[:5] for k, v in info.items()},
            domain="frequency",
        )


@pytest.mark.parametrize("fun", ["logcosh", "exp", "cube"])
def test_ica_fits_are_scikit_learns_bit_for_bit(short_batch, fun):
    """The cheaper set-up (vectorised logcosh, w_init drawn once, per-fit checks off) gives
    exactly the fit of scikit-learn's FastICA built as the module docstring says."""
    import sklearn
    from sklearn.decomposition import FastICA

    _, obs = short_batch
    ica = ica_mod._fastica(4, fun, 50, 1e-4, 0)
    n_iter = []
    for s in range(12):
        X = ica_mod.embed(obs["a1"][s] - obs["a1"][s].mean(), 4, 50)[::16]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = FastICA(
                n_components=4,
                whiten="unit-variance",
                fun=fun,
                whiten_solver="eigh",
                max_iter=50,
                random_state=0,
            ).fit(X)
            with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
                ica.fit(X)
        assert ica.n_iter_ == ref.n_iter_
        np.testing.assert_array_equal(ica.components_, ref.components_)
        np.testing.assert_array_equal(ica.mean_, ref.mean_)
        n_iter.append(ica.n_iter_)
    if fun == "logcosh":  # the default: both converged and non-converged fits were checked
        assert min(n_iter) < 50 == max(n_iter)


def test_select_combination_is_select_on_the_formed_sources():
    # The Gram-matrix route against the direct one (sources formed, then transformed).
    rng = np.random.default_rng(5)
    n, nfft = 3000, 3125
    X = rng.standard_normal((4, n)).cumsum(axis=1)
    ref = X[2] - 0.5 * X[0] + 0.1 * rng.standard_normal(n)
    unmix = rng.standard_normal((4, 4))
    f = scipy.fft.rfftfreq(nfft, DT)
    weight = ica_mod.band_weight(f, DT, SPEED, (0.05, 1.0))
    spectra = scipy.fft.rfft(np.vstack([X, ref]), n=nfft, axis=-1)
    sources_f = scipy.fft.rfft(unmix @ X, n=nfft, axis=-1)
    j, coef, resid = ica_mod.select_combination(unmix, spectra, weight)
    j_ref, coef_ref, resid_ref = ica_mod.select(sources_f, spectra[-1], weight)
    assert j == j_ref
    assert coef == pytest.approx(coef_ref, rel=1e-12)
    assert resid == pytest.approx(resid_ref, rel=1e-10, abs=1e-14)


@pytest.mark.parametrize(("channels", "lag", "stride"), [(4, 50, 16), (3, 7, 3), (2, 400, 1)])
def test_embedding_and_fit_input_by_definition(channels, lag, stride):
    x = np.random.default_rng(6).standard_normal(1001)
    expected = np.array(
        [[x[t - j * lag] if t >= j * lag else 0.0 for j in range(channels)] for t in range(1001)]
    )
    np.testing.assert_array_equal(ica_mod.embed(x, channels, lag), expected)
    got = ica_mod._fit_input(x, channels, lag, stride)
    np.testing.assert_array_equal(got, expected[::stride])
    assert got.flags.c_contiguous


def test_logcosh_is_scikit_learns():
    from sklearn.decomposition._fastica import _logcosh

    x = np.random.default_rng(3).standard_normal((4, 584)) * 2.0
    gx, g_x = ica_mod.logcosh(x.copy())
    ref_gx, ref_g_x = _logcosh(x.copy(), {})
    np.testing.assert_array_equal(gx, ref_gx)
    np.testing.assert_array_equal(g_x, ref_g_x)
    np.testing.assert_allclose(g_x, np.mean(1 / np.cosh(x) ** 2, axis=1), rtol=1e-12)


@pytest.mark.parametrize("domain", ["time", "frequency"])
def test_ica_non_convergence_is_recorded_not_raised(short_batch, domain):
    road, obs = short_batch
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        est, info = estimators.estimate_with_info(
            "ica_oracle",
            {"a1": obs["a1"][:20]},
            DT,
            SPEED,
            CAR,
            road[:20],
            max_iter=1,
            domain=domain,
        )
    assert np.all(np.isfinite(est))
    assert not info["converged"].any() and info["flag"].all()


def test_complex_fastica_separates_complex_sources():
    # Known answer: circular super-Gaussian complex sources, random complex mixing.
    rng = np.random.default_rng(4)
    p, m = 4000, 3
    S = rng.laplace(size=(p, m)) * np.exp(2j * np.pi * rng.uniform(size=(p, m)))
    V = S @ (rng.standard_normal((m, m)) + 1j * rng.standard_normal((m, m))).T
    d, E = np.linalg.eigh(V.T @ V.conj() / p)
    Z = V @ ((E / np.sqrt(d)).conj().T).T
    W, n_iter, converged = ica_mod.complex_fastica(Z, np.random.default_rng(0), max_iter=200)
    Y = Z @ W.conj().T
    corr = np.abs(Y.conj().T @ S) / np.sqrt(
        np.outer((np.abs(Y) ** 2).sum(0), (np.abs(S) ** 2).sum(0))
    )
    assert converged
    assert np.all(np.sort(corr.max(axis=1)) > 0.98)


def test_ica_frequency_variant_runs(class_c):
    road, _, noisy = class_c
    est, info = estimators.estimate_with_info(
        "ica", {"a1": noisy["a1"][:5]}, DT, SPEED, CAR, domain="frequency"
    )
    assert est.shape == (5, road.shape[1]) and np.all(np.isfinite(est))
    assert info["converged"].dtype == bool


def test_all_estimators_survive_a_silent_recording():
    a1 = np.zeros((2, 3000))
    for name in ("wiener", "kalman", "ica", "ica_oracle"):
        truth = np.zeros_like(a1) if estimators.is_oracle(name) else None
        est, info = estimators.estimate_with_info(name, {"a1": a1}, DT, SPEED, CAR, truth)
        assert np.all(np.isfinite(est)), name
        assert np.all(est == 0.0), name


def test_bad_options_raise():
    road, obs = _sinusoid_case(length=40.0)
    with pytest.raises(ValueError, match="channels"):
        estimators.estimate("ica", {"a1": obs["a1"]}, DT, SPEED, CAR, channels=1)
    with pytest.raises(ValueError, match="domain"):
        estimators.estimate("ica", {"a1": obs["a1"]}, DT, SPEED, CAR, domain="wavelet")
    with pytest.raises(ValueError, match="tol"):
        estimators.estimate("ica", {"a1": obs["a1"]}, DT, SPEED, CAR, tol=-1.0)
    with pytest.raises(ValueError, match="extension"):
        estimators.estimate("wiener", {"a1": obs["a1"]}, DT, SPEED, CAR, extension="periodic")
    with pytest.raises(ValueError, match="n00"):
        estimators.estimate("kalman", {"a1": obs["a1"]}, DT, SPEED, CAR, n00=0.0)


# --- the ORACLE bound (wiener.oracle_bound: not an estimator) --------------------------


def test_oracle_bound_is_the_full_matrix_wiener_filter():
    """The rank-one form equals S h^H (S h h^H + diag N)^-1 Z solved bin by bin with numpy
    (three sensors, a per-sample car), on the FFT of the same extended run."""
    from roadest.estimators import wiener

    rng = np.random.default_rng(4)
    n = 600
    obs = {k: rng.standard_normal((2, n)) for k in ("a1", "a2", "deflection")}
    car = CAR.replace(m1=np.array([300.0, 450.0]), k1=np.full(2, CAR.k1), c1=np.full(2, CAR.c1),
                      m2=np.full(2, CAR.m2), k2=np.full(2, CAR.k2))  # fmt: skip
    N = {"a1": np.array([0.3, 0.5]), "a2": np.array([2.0, 1.0]), "deflection": 1e-6}
    gd = np.array([2e-4, 5e-4])
    got = wiener.oracle_bound(obs, DT, SPEED, car, gd, N, waviness=2.5)
    centred = {k: v - v.mean(-1, keepdims=True) for k, v in obs.items()}
    x = {k: np.concatenate([v, v[:, ::-1]], -1) for k, v in centred.items()}  # the mirror
    nfft = scipy.fft.next_fast_len(2 * n, real=True)
    nfft += nfft % 2
    f = np.fft.rfftfreq(nfft, DT)
    keys = ("a1", "a2", "deflection")
    Z = np.stack([np.fft.rfft(x[k], nfft) for k in keys], 1)  # (samples, sensors, bins)
    h = vehicle.frequency_response(car, f)
    R = np.zeros((2, f.size), complex)
    for i in range(2):
        Nd = np.diag([np.broadcast_to(N[k], (2,))[i] for k in keys])
        for j in range(1, f.size):
            S = gd[i] * (f[j] / SPEED / iso8608.N0) ** -2.5 / SPEED
            hv = np.array([h[k][i, j] for k in keys])
            cov = S * np.outer(hv, hv.conj()) + Nd
            R[i, j] = S * hv.conj() @ np.linalg.solve(cov, Z[i, :, j])
    ref = np.fft.irfft(R, nfft)[:, :n]
    np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-10 * np.abs(ref).max())


def _oracle_theory(car, N, dt, n, gd):
    """Expected band-limited relative error (%) of the Wiener filter per sample, from its
    posterior variance S N' / (S + N'), 1/N' = sum |h_k|^2 / N_k (closed form)."""
    f = np.fft.rfftfreq(4 * n, dt)[1:]
    h = vehicle.frequency_response(car, f)
    den = sum(np.abs(h[k]) ** 2 / np.reshape(N[k], (-1, 1)) for k in N)
    S = gd * (f / SPEED / iso8608.N0) ** -2.0 / SPEED
    band = (f / SPEED >= 0.05) & (f / SPEED <= 1.0)
    post = S / (1 + S * den)
    return 100 * np.sqrt(post[:, band].sum(-1) / S[band].sum())


def test_oracle_bound_reaches_its_closed_form_error():
    """Three sensors at 9.5 dB, per-sample cars 60 % off nominal: the measured error of the
    oracle is its closed-form expectation (measured 3.50 % against 3.37 %, 4 % apart: the
    finite run and its ends); a1 alone on clean data is exact to 0.1 % (measured 0.11 %)."""
    from roadest.estimators import wiener

    rng = np.random.default_rng(12)
    n = 20
    prof = iso8608.taper(iso8608.profile("C", 140.0, DX, rng, n_profiles=n), DX, 5.0)
    road = vehicle.road_to_time(prof, DX, SPEED, DT)
    u = rng.uniform(-0.6, 0.6, size=(3, n))
    car = CAR.replace(
        m1=CAR.m1 * (1 + u[0]), k1=CAR.k1 * (1 + u[1]), c1=CAR.c1 * (1 + u[2]),
        m2=np.full(n, CAR.m2), k2=np.full(n, CAR.k2),
    )  # fmt: skip
    clean = vehicle.simulate(car, road, DT).sensors()
    obs = {k: noise.add_noise(v, 9.5, rng) for k, v in clean.items()}
    N = {k: 2 * DT * noise.noise_std(v, 9.5) ** 2 for k, v in clean.items()}
    gd = iso8608.GD_N0["C"]
    err = metrics.relative_error(
        road, wiener.oracle_bound(obs, DT, SPEED, car, gd, N), DT, SPEED, margin_m=20.0
    )
    theory = _oracle_theory(car, N, DT, road.shape[1], gd)
    assert err.mean() == pytest.approx(theory.mean(), rel=0.12)
    a1 = {"a1": noise.add_noise(clean["a1"], 90.0, rng)}
    exact = wiener.oracle_bound(
        a1, DT, SPEED, car, gd, {"a1": 2 * DT * noise.noise_std(clean["a1"], 90.0) ** 2}
    )
    assert metrics.relative_error(road, exact, DT, SPEED, margin_m=20.0).mean() < 0.3


def test_force_response_solves_the_equations_of_motion():
    """The response to an internal force per unit sprung mass, against numpy's solve of the
    state-space model with the force as input (tyre damping included)."""
    from roadest.estimators import wiener

    m1, m2, k1, k2, c1, c2 = 300.0, 59.0, CAR.k1, CAR.k2, CAR.c1, 400.0
    car = vehicle.QuarterCar(m1=m1, m2=m2, k1=k1, k2=k2, c1=c1, c2=c2)
    A = np.array(
        [[0, 0, 1, 0], [0, 0, 0, 1],
         [-k1 / m1, k1 / m1, -c1 / m1, c1 / m1],
         [k1 / m2, -(k1 + k2) / m2, c1 / m2, -(c1 + c2) / m2]]
    )  # fmt: skip
    B = np.array([0, 0, -1.0, m1 / m2])  # phi = F / m1: -phi on the body, m1 phi / m2 on the wheel
    f = np.linspace(0.2, 40.0, 25)
    got = wiener.force_response(car, f)
    for i, fi in enumerate(f):
        s = 2j * np.pi * fi
        x = np.linalg.solve(s * np.eye(4) - A, B)
        np.testing.assert_allclose(got["a1"][i], s * x[2], rtol=1e-10)
        np.testing.assert_allclose(got["a2"][i], s * x[3], rtol=1e-10)
        np.testing.assert_allclose(got["deflection"][i], x[0] - x[1], rtol=1e-10)


def test_a_blind_estimator_may_not_reuse_an_oracles_fits():
    for source in ("ica_oracle", "some_future_oracle"):
        with pytest.raises(ValueError, match=f"blind.*oracle {source!r}"):
            estimators.register("bad_reuse", sensors=("a1",), fit_from=source)
    assert "bad_reuse" not in estimators.NAMES
    estimators.register("reuse_oracle", sensors=("a1",), oracle=True, fit_from="ica_oracle")
    assert "reuse_oracle" not in estimators.NAMES  # the decorator was not applied
