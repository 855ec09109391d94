"""Tests of roadest.iri against published references and closed-form properties.

Published references used here
------------------------------
* The state-transition coefficients ST (4x4) and PR (4) of the golden car for sample
  intervals of 0.25 m and 0.10 m, as printed with Sayers' IRI program (World Bank Technical
  Papers 45 and 46, Sayers, Gillespie, Queiroz / Paterson 1986; the same numbers are in the
  program listing of ASTM E1926 and Sayers 1995, TRR 1501). They are copied below as
  printed (7 significant digits), from the reproduction in the CRAN package rroad 0.0.5
  (github.com/vsimko/rroad, R/iri.R: IRI_COEF_250, IRI_COEF_100); the 0.25 m set is also in
  the matlab code of Sroubek, Sorel & Zak, "Precise International Roughness Index
  Calculation", Int. J. Pavement Res. Technol. (2021), github.com/michalsorel/iri, iri.m.

The sinusoid test builds its own golden car from the constants of ASTM E1926 and uses
scipy.signal.freqresp, independent of the module's filter.
"""

import numpy as np
import pytest
import scipy.signal

from roadest import iri

# World Bank Technical Paper 46 / Sayers' program, dx = 0.25 m (as printed).
ST_250 = np.array(
    [
        [0.9966071, 1.091514e-02, -2.083274e-03, 3.190145e-04],
        [-0.5563044, 0.9438768, -0.8324718, 5.064701e-02],
        [2.153176e-02, 2.126763e-03, 0.7508714, 8.221888e-03],
        [3.335013, 0.3376467, -39.12762, 0.4347564],
    ]
)
PR_250 = np.array([5.476107e-03, 1.388776, 0.2275968, 35.79262])
# dx = 0.10 m (as printed).
ST_100 = np.array(
    [
        [0.9994014, 4.442351e-03, 2.188854e-04, 5.72179e-05],
        [-0.2570548, 0.975036, 7.966216e-03, 2.458427e-02],
        [3.960378e-03, 3.814527e-04, 0.9548048, 4.055587e-03],
        [1.687312, 0.1638951, -19.34264, 0.7948701],
    ]
)
PR_100 = np.array([3.793992e-04, 0.2490886, 4.123478e-02, 17.65532])


def random_profile(rng, n, dx, roughness=2e-3):
    """A rough profile: a random walk (white slope spectrum, the same at any dx), m."""
    return np.cumsum(rng.normal(0.0, roughness * np.sqrt(dx), size=n))


@pytest.mark.parametrize("dx, st, pr", [(0.25, ST_250, PR_250), (0.10, ST_100, PR_100)])
def test_transition_matches_published_coefficients(dx, st, pr):
    ST, PR = iri.transition(dx)
    # 7 printed digits: relative 1e-6 on the large entries, about 1e-9 absolute on the small.
    np.testing.assert_allclose(ST, st, rtol=2e-6, atol=5e-8)
    # PR[0] of the printed 0.1 m table differs from expm by 3e-7 absolute (0.07 %), the size
    # of a truncated series in the original program; it weighs nothing against the others.
    np.testing.assert_allclose(PR, pr, rtol=2e-6, atol=5e-7)


def sayers_reference(y, dx, st, pr):
    """The published algorithm, step by step: 11 m initialisation, 250 mm base, recursion."""
    k = max(1, round(0.25 / dx))
    n0 = round(11.0 / dx)
    s0 = (y[n0] - y[0]) / (n0 * dx)
    z = np.array([s0, 0.0, s0, 0.0])
    total = 0.0
    for i in range(len(y) - k):
        z = st @ z + pr * ((y[i + k] - y[i]) / (k * dx))
        total += abs(z[0] - z[2])
    return 1000.0 * total / (len(y) - k)


@pytest.mark.parametrize("dx, st, pr", [(0.25, ST_250, PR_250), (0.10, ST_100, PR_100)])
def test_iri_equals_published_algorithm_with_published_coefficients(dx, st, pr):
    rng = np.random.default_rng(11)
    y = random_profile(rng, int(round(300 / dx)) + 1, dx)
    ref = sayers_reference(y, dx, st, pr)
    assert 1.0 < ref < 20.0  # a realistic roughness, so the comparison means something
    assert iri.iri(y, dx) == pytest.approx(ref, rel=2e-5)


def test_zero_and_constant_slope_profiles_give_zero():
    dx = 0.05
    x = np.arange(4001) * dx
    assert iri.iri(np.zeros_like(x), dx) == pytest.approx(0.0, abs=1e-12)
    assert iri.iri(0.37 + 0.03 * x, dx) == pytest.approx(0.0, abs=1e-9)
    assert iri.iri(-2.0 - 0.08 * x, dx) == pytest.approx(0.0, abs=1e-9)


def test_linear_in_amplitude_and_blind_to_offset_and_grade():
    rng = np.random.default_rng(3)
    dx = 0.05
    y = random_profile(rng, 3001, dx)
    base = iri.iri(y, dx)
    assert base > 0.5
    for a in (0.1, 3.0, -2.0):
        assert iri.iri(a * y, dx) == pytest.approx(abs(a) * base, rel=1e-10)
    x = np.arange(y.size) * dx
    assert iri.iri(y + 5.0 + 0.04 * x, dx) == pytest.approx(base, rel=1e-9)


def independent_gain(wavelength, dx):
    """|z_s - z_u| per unit slope amplitude of a sinusoid, from scipy.signal.freqresp.

    Golden car of ASTM E1926 (k1 = 653, k2 = 63.3, c = 6, mu = 0.15, 80 km/h), times the
    250 mm moving average sinc(0.25 / L) and the slope held over each interval sinc(dx / L).
    """
    k1, k2, c, mu, v = 653.0, 63.3, 6.0, 0.15, 80 / 3.6
    A = np.array(
        [[0, 1, 0, 0], [-k2, -c, k2, c], [0, 0, 0, 1], [k2 / mu, c / mu, -(k1 + k2) / mu, -c / mu]],
        float,
    )
    B = np.array([[0], [0], [0], [k1 / mu]], float)
    Cm = np.array([[1, 0, -1, 0]], float)
    sys = scipy.signal.StateSpace(A, B, Cm, np.zeros((1, 1))).to_zpk()
    w = 2 * np.pi * v / np.asarray(wavelength, float)
    _, h = scipy.signal.freqresp(sys, w=w)
    return np.abs(h) * np.abs(np.sinc(0.25 / wavelength)) * np.abs(np.sinc(dx / wavelength))


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")  # ss -> zpk of the reference
@pytest.mark.parametrize("wavelength", [1.0, 2.4, 5.0, 15.4, 40.0])
def test_sinusoid_iri_matches_frequency_response(wavelength):
    dx, a = 0.05, 0.004
    x = np.arange(int(round(1500 / dx)) + 1) * dx
    y = a * np.sin(2 * np.pi * x / wavelength)
    edges, seg = iri.iri_segments(y, dx, 100.0, partial=False)
    steady = seg[1:].mean()  # the first 100 m hold the start-up transient
    slope_amplitude = a * 2 * np.pi / wavelength
    expected = (
        1000.0 * independent_gain(np.array([wavelength]), dx)[0] * slope_amplitude * 2 / np.pi
    )
    assert steady == pytest.approx(expected, rel=5e-3)


def test_two_dimensional_input_is_row_by_row():
    rng = np.random.default_rng(5)
    dx = 0.1
    ys = np.stack([random_profile(rng, 1201, dx) for _ in range(3)])
    np.testing.assert_allclose(iri.iri(ys, dx), [iri.iri(row, dx) for row in ys], rtol=1e-12)


def test_segments_average_to_the_whole_iri():
    rng = np.random.default_rng(8)
    dx = 0.05
    y = random_profile(rng, int(round(350 / dx)) + 1, dx)
    edges, seg = iri.iri_segments(y, dx, 100.0)
    np.testing.assert_allclose(edges[:4], [0, 100, 200, 300])
    k = iri.base_intervals(dx)
    assert edges[-1] == pytest.approx(
        (y.size - 1 - k + 1) * dx
    )  # the last interval whose slope base fits
    weights = np.diff(edges)
    assert np.sum(weights * seg) / np.sum(weights) == pytest.approx(iri.iri(y, dx), rel=1e-6)
    edges_full, seg_full = iri.iri_segments(y, dx, 100.0, partial=False)
    assert len(seg_full) == 3 and np.allclose(seg_full, seg[:3])


@pytest.mark.parametrize(
    "profile, dx, match",
    [
        (np.zeros(1000), 0.5, "dx"),
        (np.zeros(1000), -0.1, "dx"),
        (np.zeros(100), 0.1, "11"),
        (np.r_[np.zeros(500), np.nan, np.zeros(500)], 0.05, "NaN"),
    ],
)
def test_bad_input_raises(profile, dx, match):
    with pytest.raises(ValueError, match=match):
        iri.iri(profile, dx)


# ----------------------------------------------------------------------------- irregular spacing


def irregular_profile(rng, length=120.0, n=700, roughness=2e-5):
    """Points at random distances (0 to ``length``, both ends included) of a random road."""
    base = np.arange(0.0, length + 1e-9, 0.005)
    yb = np.cumsum(rng.normal(0.0, 1.0, base.size)) * roughness
    yb -= np.polyval(np.polyfit(base, yb, 1), base)
    x = np.unique(np.r_[0.0, rng.uniform(0.0, length, n), length])
    return x, np.interp(x, base, yb)


def test_irregular_converges_to_the_uniform_method_on_finer_grids():
    x, y = irregular_profile(np.random.default_rng(11))
    exact = iri.iri_irregular(x, y)
    errors = []
    for dx in (0.05, 0.01, 0.005):  # steps that divide the 250 mm base
        grid = np.arange(x[0], x[-1] + 1e-9, dx)
        errors.append(abs(iri.iri(np.interp(grid, x, y), dx) / exact - 1))
    # measured 2.6e-4, 3.2e-5, 2.2e-5 (the last two near the 0.02 m evaluation step's floor)
    assert errors[0] < 1e-3 and errors[1] < 1e-4 and errors[2] < 1e-4


@pytest.mark.heavy
def test_irregular_equals_solve_ivp_on_the_piecewise_linear_input():
    from scipy.integrate import solve_ivp

    x, y = irregular_profile(np.random.default_rng(12), length=40.0, n=250)
    A, B, c = iri.golden_car()
    s0 = (np.interp(x[0] + iri.INIT_M, x, y) - y[0]) / iri.INIT_M
    end = x[-1] - iri.BASE_M

    def u(p):  # the 250 mm moving average of the slope of the linear interpolant
        return (np.interp(p + iri.BASE_M, x, y) - np.interp(p, x, y)) / iri.BASE_M - s0

    def rhs(p, z):
        dz = (A @ z[:4] + B * u(p)) / iri.SPEED
        return np.r_[dz, abs(c @ z[:4])]

    sol = solve_ivp(
        rhs, (x[0], end), np.zeros(5), method="DOP853", rtol=1e-10, atol=1e-13, max_step=0.01
    )
    reference = 1000.0 * sol.y[4, -1] / (end - x[0])
    # measured 8.5e-6 relative
    assert iri.iri_irregular(x, y) == pytest.approx(reference, rel=1e-4)


def test_irregular_on_uniform_grids_matches_the_uniform_method():
    rng = np.random.default_rng(13)
    x, y = irregular_profile(rng)
    exact = iri.iri_irregular(x, y)
    diffs = {}
    for dx in (0.05, 0.01):
        grid = np.arange(0.0, x[-1] + 1e-9, dx)
        yy = np.interp(grid, x, y)
        diffs[dx] = abs(iri.iri_irregular(grid, yy) / iri.iri(yy, dx) - 1)
    # the uniform method holds the smoothed slope over each step: measured 1.3e-3 and 1.7e-4
    assert diffs[0.05] < 3e-3 and diffs[0.01] < 3e-4 and diffs[0.01] < diffs[0.05] / 5
    assert exact > 0


def test_irregular_segments_add_up_and_follow_the_whole():
    x, y = irregular_profile(np.random.default_rng(14), length=250.0, n=1500)
    edges, values = iri.iri_segments_irregular(x, y, 100.0)
    assert np.allclose(edges, [0.0, 100.0, 200.0, 250.0 - iri.BASE_M])
    whole = iri.iri_irregular(x, y)
    # the segment ends add evaluation points: measured 2.5e-8 relative
    assert np.sum(values * np.diff(edges)) / (edges[-1] - edges[0]) == pytest.approx(
        whole, rel=1e-6
    )
    # against the uniform method per segment on a 0.01 m grid (measured 1.0e-4 worst)
    grid = np.arange(0.0, x[-1] + 1e-9, 0.01)
    _, uniform = iri.iri_segments(np.interp(grid, x, y), 0.01, 100.0)
    assert np.allclose(values, uniform, rtol=1e-3)


def test_irregular_zero_for_a_line_and_linear_in_amplitude():
    x, y = irregular_profile(np.random.default_rng(15), length=30.0, n=200)
    assert iri.iri_irregular(x, 0.02 * x + 1.0) == pytest.approx(0.0, abs=1e-9)
    assert iri.iri_irregular(x, 3 * y + 0.01 * x) == pytest.approx(
        3 * iri.iri_irregular(x, y), rel=1e-9
    )
    with pytest.raises(ValueError, match="at least 11.25 m"):
        iri.iri_irregular(x[:5], y[:5])
    with pytest.raises(ValueError, match="strictly increasing"):
        iri.iri_irregular(x[::-1], y)
