"""ISO 8608 roads against the standard's closed forms (Welch PSD from scipy.signal)."""

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from roadest import iso8608, vehicle

DX = 0.05
LENGTH = 1000.0
# Bands of the checks, cycles/m. The white-noise model's first-order cut-off at n00 = 0.011
# halves its PSD there, so the variance check starts where both models follow ISO's law.
VAR_BAND = (0.05, 2.83)
FIT_BAND = (0.05, 1.0)


def test_class_table_matches_iso():
    expected = {
        "A": 16,
        "B": 64,
        "C": 256,
        "D": 1024,
        "E": 4096,
        "F": 16384,
        "G": 65536,
        "H": 262144,
    }
    for c, g in expected.items():
        assert iso8608.GD_N0[c] == pytest.approx(g * 1e-6)
        lo, hi = iso8608.LIMITS[c]
        if c != "A":
            assert lo == pytest.approx(g * 1e-6 / 2)
        if c != "H":
            assert hi == pytest.approx(g * 1e-6 * 2)


def test_class_a_sigma_closed_form():
    # ISO 8608 (docs/design.md, "Reference facts"): class A over the ISO band has sigma ~3.8 mm, doubling per class.
    assert np.sqrt(iso8608.band_variance(iso8608.GD_N0["A"])) == pytest.approx(3.8e-3, rel=0.01)
    assert np.sqrt(iso8608.band_variance(iso8608.GD_N0["B"])) == pytest.approx(7.6e-3, rel=0.01)


@pytest.fixture(scope="module")
def welch_fits():
    """For 20 realisations of 1 km per (class, method): fitted level, slope, band variance."""
    out = {}
    for k, method in enumerate(iso8608.METHODS):
        for j, c in enumerate("ACE"):
            rng = np.random.default_rng([2024, k, j])
            roads = iso8608.profile(c, LENGTH, DX, rng, method=method, n_profiles=20)
            n, g = scipy.signal.welch(roads, fs=1 / DX, nperseg=8192, axis=-1)
            sel = (n >= FIT_BAND[0]) & (n <= FIT_BAND[1])
            slope, intercept = np.polyfit(
                np.log10(n[sel] / 0.1), np.log10(g[:, sel].mean(axis=0)), 1
            )
            level = np.mean(g[:, sel].mean(axis=0) * (n[sel] / 0.1) ** 2)
            vsel = (n >= VAR_BAND[0]) & (n <= VAR_BAND[1])
            band_var = np.trapezoid(g[:, vsel].mean(axis=0), n[vsel])
            out[method, c] = (level, slope, band_var, roads)
    return out


@pytest.mark.parametrize("method", iso8608.METHODS)
@pytest.mark.parametrize("road_class", list("ACE"))
def test_welch_psd_follows_iso(welch_fits, method, road_class):
    level, slope, band_var, _ = welch_fits[method, road_class]
    gd = iso8608.GD_N0[road_class]
    assert level == pytest.approx(gd, rel=0.10)
    assert abs(slope + 2) <= 0.15
    assert band_var == pytest.approx(iso8608.band_variance(gd, VAR_BAND), rel=0.10)


def test_spectral_variance_over_iso_band():
    rng = np.random.default_rng(7)
    roads = iso8608.profile("C", LENGTH, DX, rng, n_profiles=20)
    # Deterministic harmonic amplitudes: the variance is the closed form up to bin edges.
    assert roads.var(axis=1).mean() == pytest.approx(
        iso8608.band_variance(iso8608.GD_N0["C"]), rel=0.05
    )


def test_fit_gd_n0_and_classify(welch_fits):
    for (_method, c), (_, _, _, roads) in welch_fits.items():
        fitted = iso8608.fit_gd_n0(roads, DX, FIT_BAND)
        assert fitted.shape == (20,)
        assert np.mean(fitted) == pytest.approx(iso8608.GD_N0[c], rel=0.10)
        assert (iso8608.classify(fitted) == c).mean() >= 0.95
        level, slope = iso8608.fit_power_law(roads, DX, FIT_BAND)
        assert abs(np.mean(slope) + 2) < 0.15


def test_classify_edges():
    assert iso8608.classify(16e-6) == "A"
    assert iso8608.classify(31.9e-6) == "A"
    assert iso8608.classify(32e-6) == "B"
    assert iso8608.classify(256e-6) == "C"
    assert iso8608.classify(1e3) == "H"
    assert list(iso8608.classify([1e-6, 600e-6])) == ["A", "D"]


def test_profile_grid_and_reproducibility():
    a = iso8608.profile("B", 100, 0.1, np.random.default_rng(1))
    b = iso8608.profile("B", 100, 0.1, np.random.default_rng(1))
    assert a.shape == (1001,)
    np.testing.assert_array_equal(a, b)


def test_taper():
    rng = np.random.default_rng(3)
    road = iso8608.profile("C", 50, 0.05, rng)
    t = iso8608.taper(road, 0.05, 5.0)
    assert t[0] == 0.0
    np.testing.assert_array_equal(t[100:], road[100:])
    assert np.all(np.abs(t[:100]) <= np.abs(road[:100]))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"road_class": "Z"}, "road_class"),
        ({"road_class": 3}, "road_class"),
        ({"length": -1}, "length"),
        ({"length": np.inf}, "length"),
        ({"dx": 0}, "dx"),
        ({"dx": np.nan}, "dx"),
        ({"dx": 0.5}, "dx must be <="),
        ({"method": "fourier"}, "method"),
    ],
)
def test_profile_bad_input(kwargs, match):
    args = {
        "road_class": "C",
        "length": 100.0,
        "dx": 0.05,
        "rng": np.random.default_rng(0),
    } | kwargs
    with pytest.raises(ValueError, match=match):
        iso8608.profile(**args)


def test_bad_fit_and_classify_input():
    with pytest.raises(ValueError, match="road"):
        iso8608.fit_gd_n0(np.array([0.0, np.nan, 1.0] * 10), 0.05)
    with pytest.raises(ValueError, match="band"):
        iso8608.fit_gd_n0(np.zeros(1000), 0.05, band=(1.0, 0.5))
    with pytest.raises(ValueError, match="gd_n0"):
        iso8608.classify(-1.0)


# --- ISO 8608's general law Gd(n) = Gd(n0) (n/n0)^-w -------------------------------------

WAVINESSES = [1.0, 1.5, 2.5, 3.0, 3.5]
N_WAVY = 100  # profiles of 1 km per waviness


@pytest.mark.parametrize("w", [1.0, 1.0 + 1e-9, 1.25, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0])
@pytest.mark.parametrize("band", [iso8608.ISO_BAND, (0.05, 1.0), (0.2, 0.3)])
def test_band_variance_is_the_iso_integral(w, band):
    gd = iso8608.GD_N0["C"]
    ref, err = scipy.integrate.quad(lambda n: gd * (n / 0.1) ** -w, *band, epsabs=0, limit=200)
    assert iso8608.band_variance(gd, band, w) == pytest.approx(ref, rel=1e-9)
    np.testing.assert_allclose(iso8608.psd_level([0.1, 0.2], gd, w), [gd, gd * 2.0**-w], rtol=1e-14)


def test_band_variance_at_w_1_is_the_log_form():
    gd, (n1, n2) = iso8608.GD_N0["B"], iso8608.ISO_BAND
    assert iso8608.band_variance(gd, waviness=1.0) == pytest.approx(gd * 0.1 * np.log(n2 / n1))


@pytest.fixture(scope="module")
def wavy_roads():
    """N_WAVY spectral profiles of 1 km (class C) per waviness, with their Welch PSD."""
    out = {}
    for j, w in enumerate(WAVINESSES):
        roads = iso8608.profile(
            "C", LENGTH, DX, np.random.default_rng([2025, j]), n_profiles=N_WAVY, waviness=w
        )
        n, g = scipy.signal.welch(roads, fs=1 / DX, nperseg=8192, axis=-1)
        out[w] = roads, n, g
    return out


@pytest.mark.parametrize("w", WAVINESSES)
def test_variance_over_a_band_follows_the_iso_integral(wavy_roads, w):
    # Welch (Hann, 8192 points) band power integrated over the bins from 0.05 to 2.83
    # cycles/m against the closed form over the same span. Measured: ratio within 1.5 % of
    # 1, standard error of the 40-profile mean 1-2 %; here 100 profiles.
    _, n, g = wavy_roads[w]
    sel = (n >= VAR_BAND[0]) & (n <= VAR_BAND[1])
    got = scipy.integrate.trapezoid(g[:, sel].mean(axis=0), n[sel])
    ref = iso8608.band_variance(iso8608.GD_N0["C"], (n[sel][0], n[sel][-1]), w)
    assert got == pytest.approx(ref, rel=0.04)


@pytest.mark.parametrize("w", WAVINESSES)
def test_fitted_waviness_is_unbiased(wavy_roads, w):
    # Measured on 400 profiles of 1 km per w (1 to 4): |bias| <= 0.0024, sd 0.026-0.030.
    roads, _, _ = wavy_roads[w]
    gd, fitted = iso8608.fit_waviness(roads, DX, FIT_BAND)
    assert fitted.shape == gd.shape == (N_WAVY,)
    sd = fitted.std(ddof=1)
    assert sd < 0.06
    assert abs(fitted.mean() - w) <= 4 * sd / np.sqrt(N_WAVY)
    # Gd(n0) from the same fit: sd 0.042-0.047 per profile, bias up to +0.7 % (w = 3.5).
    assert np.mean(gd) == pytest.approx(iso8608.GD_N0["C"], rel=0.007 + 3 * 0.047 / np.sqrt(N_WAVY))
    level, slope = iso8608.fit_power_law(roads, DX, FIT_BAND)
    np.testing.assert_array_equal(fitted, -slope)
    np.testing.assert_array_equal(gd, level)


def test_waviness_changes_the_spectrum_not_the_default():
    rng = np.random.default_rng
    a = iso8608.profile("C", 100.0, DX, rng(5))
    np.testing.assert_array_equal(a, iso8608.profile("C", 100.0, DX, rng(5), waviness=2.0))
    assert not np.array_equal(a, iso8608.profile("C", 100.0, DX, rng(5), waviness=2.5))


@pytest.mark.parametrize("w", [0.99, 4.01, -2.0, np.nan, np.inf, "steep", None])
def test_bad_waviness_refused(w):
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"waviness must be .*\[1, 4\]"):
        iso8608.profile("C", 100.0, DX, rng, waviness=w)
    with pytest.raises(ValueError, match=r"waviness.*\[1, 4\]"):
        iso8608.psd_level(0.2, 1e-4, w)
    with pytest.raises(ValueError, match=r"waviness.*\[1, 4\]"):
        iso8608.band_variance(1e-4, waviness=w)


def test_white_noise_models_w_2_only():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="white_noise.*slope 2 only"):
        iso8608.profile("C", 100.0, DX, rng, method="white_noise", waviness=2.5)
    assert iso8608.profile("C", 100.0, DX, rng, method="white_noise", waviness=2).shape == (2001,)


def test_psd_of_a_row_does_not_depend_on_its_batch():
    """A sample's PSD (and so its fitted Gd(n0), class and gd_error) is the same computed
    alone or with others, also for a window cut from longer runs (a strided batch: scipy's
    FFT rounds such batches differently from single rows unless they are made contiguous)."""
    rng = np.random.default_rng(0)
    profiles = iso8608.profile("C", 40.0, 0.05, rng, n_profiles=4)
    runs = vehicle.road_to_time(profiles, 0.05, 15.0, 1e-3)  # as the truth stage makes them
    window = runs[:, 667:2000]  # the central window: not C-contiguous
    assert not window.flags["C_CONTIGUOUS"]
    _, together = iso8608.psd(window, 0.015)
    gd = iso8608.fit_gd_n0(window, 0.015)
    for i in range(4):
        _, alone = iso8608.psd(window[i : i + 1], 0.015)
        assert np.array_equal(together[i], alone[0])
        assert iso8608.fit_gd_n0(window[i], 0.015) == gd[i]
