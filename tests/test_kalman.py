"""kalman's modal filter and smoother against the plain step-by-step recursions written here:
random stable systems, the real model's gains over the study's cars and noise levels, the
fallback to the recursion, and kalman_road end to end."""

import numpy as np
import pytest
import scipy.linalg

from roadest import noise, vehicle
from roadest.estimators import kalman as kalman_mod

DT = 1e-3
SPEED = 15.0


def plain(y, Phi, C, K, J, row):
    """x_{k|k} = (I - K C) Phi x_{k-1|k-1} + K y_k from zero; x_{N|N} the last filtered
    state, x_{k|N} = J x_{k+1|N} + (I - J Phi) x_{k|k}; returns row . x_{k|N} per sample."""
    ns, n = y.shape
    d = Phi.shape[0]
    out = np.empty((ns, n))
    for s in range(ns):
        F = (np.eye(d) - np.outer(K[s], C)) @ Phi
        M = np.eye(d) - J[s] @ Phi
        xf = np.empty((n, d))
        x = np.zeros(d)
        for k in range(n):
            x = F @ x + K[s] * y[s, k]
            xf[k] = x
        x = xf[-1]
        out[s, -1] = row @ x
        for k in range(n - 2, -1, -1):
            x = J[s] @ x + M @ xf[k]
            out[s, k] = row @ x
    return out


def rel_err(a, b):
    """Largest difference per sample over that sample's largest |b|."""
    return np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)


def _with_spectrum(rng, eig):
    """A real 5x5 matrix with the given eigenvalues (pairs as (r, theta) give r e^(+-i theta))
    in a random, moderately conditioned basis."""
    blocks = []
    for e in eig:
        if isinstance(e, tuple):
            r, th = e
            blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
        else:
            blocks.append(np.array([[e]]))
    T = np.eye(5) + 0.3 * rng.standard_normal((5, 5))
    return T @ scipy.linalg.block_diag(*blocks) @ np.linalg.inv(T)


def _random_systems(rng, ns):
    """Phi, C, and per-sample K, J whose F = (I - K C) Phi and J are stable, with slow modes
    (|lambda| up to 0.999 in J, about 0.997 in F) and fast ones, complex and real, as the road model has."""
    spectra = [
        [(0.999, 0.001), (0.95, 0.07), 0.99],
        [(0.99, 0.2), 0.5, -0.3, 0.9],
        [0.999, 0.8, (0.7, 1.0), 0.1],
        [(0.998, 0.0005), (0.9, 0.3), -0.2],
    ]
    Phi = _with_spectrum(rng, [(0.997, 0.001), (0.95, 0.07), 0.99])
    C = rng.standard_normal(5)
    K = 3e-4 * rng.standard_normal((ns, 5))
    J = np.stack([_with_spectrum(rng, spectra[s % len(spectra)]) for s in range(ns)])
    F = (np.eye(5)[None] - K[:, :, None] * C) @ Phi
    assert np.abs(np.linalg.eigvals(F)).max() < 1.0 and np.abs(np.linalg.eigvals(J)).max() < 1.0
    return Phi, C, K, J


@pytest.mark.parametrize("n, block", [(1000, 32), (997, 7), (5, 32), (40, 1)])
def test_smooth_matches_the_plain_recursion_on_random_systems(n, block):
    rng = np.random.default_rng(5)
    Phi, C, K, J = _random_systems(rng, 4)
    y = rng.standard_normal((4, n))
    row = rng.standard_normal(5)
    got = kalman_mod._smooth(y, Phi, C, K, J, row, block=block)
    assert rel_err(got, plain(y, Phi, C, K, J, row)).max() < 2e-12  # measured 6.0e-13


def _model_gains(car, snr_db, n):
    """The scaled road model of kalman_road, its gains at the given a1 SNRs (the signal
    variance from the model), and a simulated a1 of n steps (class C, car itself)."""
    Phi, Q1, C = kalman_mod.road_model(car, DT, SPEED)
    sd = np.sqrt(np.diag(scipy.linalg.solve_discrete_lyapunov(Phi, Q1)))
    Phi, Q1, C = Phi * sd[None, :] / sd[:, None], Q1 / np.outer(sd, sd), C * sd
    signal = C @ scipy.linalg.solve_discrete_lyapunov(Phi, Q1) @ C
    R = signal * 10.0 ** (-np.asarray(snr_db) / 10.0)
    K, J = kalman_mod.steady_gains(Phi, np.ones((len(R), 1, 1)) * Q1[None], C, R)
    rng = np.random.default_rng(3)
    road = 0.005 * np.cumsum(rng.standard_normal((len(R), n)), axis=1) * np.sqrt(DT)
    a1 = vehicle.simulate(car, road, DT).sensors()["a1"]
    a1 = noise.add_noise(a1, 20.0, rng) / np.std(a1) * np.sqrt(signal)
    return a1, Phi, C, K, J, sd


@pytest.mark.parametrize(
    "factors", [(1, 1, 1), (0.4, 0.4, 0.4), (1.6, 1.6, 1.6), (0.4, 1.6, 0.4), (1.6, 0.4, 1.6)]
)
def test_smooth_matches_the_plain_recursion_on_the_model_gains(factors):
    # The study's cars (the paper's +-60 % on m1, k1, c1) at 60 dB (kalman's floor, where an
    # exact recording ends up), 55.8 dB (the nominal car's least well-conditioned modal
    # form), 20, 9.5 and 3.5 dB.
    car = vehicle.PAPER_CAR
    car = car.replace(m1=car.m1 * factors[0], k1=car.k1 * factors[1], c1=car.c1 * factors[2])
    a1, Phi, C, K, J, sd = _model_gains(car, [60.0, 55.8, 20.0, 9.5, 3.5], 2500)
    row = np.eye(5)[4] * sd[4]
    got = kalman_mod._smooth(a1, Phi, C, K, J, row)
    assert rel_err(got, plain(a1, Phi, C, K, J, row)).max() < 1e-10  # measured 3.1e-11


def test_ill_conditioned_samples_take_the_recursion(monkeypatch):
    rng = np.random.default_rng(8)
    Phi, C, K, J = _random_systems(rng, 3)
    # Sample 1: a J with a Jordan block (eigenvalue 0.9, three times), whose eigenvector
    # basis is singular to rounding.
    T = np.eye(5) + 0.3 * rng.standard_normal((5, 5))
    jordan = np.diag([0.9, 0.9, 0.9, 0.3, -0.2]) + np.diag([1.0, 1.0, 0, 0], 1)
    J[1] = T @ jordan @ np.linalg.inv(T)
    assert np.linalg.cond(np.linalg.eig(J[1])[1]) > 1e10
    y = rng.standard_normal((3, 600))
    row = rng.standard_normal(5)
    rows = []
    recursive = kalman_mod._smooth_recursive

    def counted(a1, *args):
        rows.append(a1.shape[0])
        return recursive(a1, *args)

    monkeypatch.setattr(kalman_mod, "_smooth_recursive", counted)
    ref = plain(y, Phi, C, K, J, row)
    got = kalman_mod._smooth(y, Phi, C, K, J, row)
    assert rows == [1]  # only the ill-conditioned sample
    assert rel_err(got, ref).max() < 1e-12  # measured 2.9e-13
    # The modal form on that sample would be far off: the fallback is needed.
    forced = kalman_mod._smooth(y, Phi, C, K, J, row, max_cond=np.inf)
    assert rel_err(forced, ref)[1] > 1e-7  # measured 5.1e-6
    rows.clear()
    every = kalman_mod._smooth(y, Phi, C, K, J, row, max_cond=1.0)
    assert rows == [3]
    assert rel_err(every, ref).max() < 1e-13  # measured 1.8e-14
    rows.clear()
    kalman_mod._smooth(y, Phi, C, K, J, row, max_gain=1.0)  # every sample has slow modes
    assert rows == [3]


def test_kalman_road_equals_the_plain_recursion_path(monkeypatch):
    car = vehicle.PAPER_CAR
    rng = np.random.default_rng(4)
    road = 0.01 * np.cumsum(rng.standard_normal((3, 3000)), axis=1) * np.sqrt(DT)
    a1 = vehicle.simulate(car.replace(m1=car.m1 * 1.3), road, DT).sensors()["a1"]
    a1 = np.vstack([a1, noise.add_noise(a1[:2], 3.5, rng)])
    est, info = kalman_mod.kalman_road(a1, DT, SPEED, car, chunk=2)
    monkeypatch.setattr(
        kalman_mod, "_smooth", lambda y, Phi, C, K, J, row: plain(y, Phi, C, K, J, row)
    )
    ref, ref_info = kalman_mod.kalman_road(a1, DT, SPEED, car, chunk=2)
    np.testing.assert_array_equal(info["noise_std"], ref_info["noise_std"])
    assert rel_err(est, ref).max() < 5e-11  # measured 1.4e-11
