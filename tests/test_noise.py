import numpy as np
import pytest

from roadest import noise


@pytest.mark.parametrize("snr_db", [0.9, 3.5, 9.5, 20.0, -3.0])
def test_measured_snr(snr_db):
    rng = np.random.default_rng(11)
    t = np.arange(200_000) * 1e-3
    clean = np.vstack([np.sin(2 * np.pi * 1.3 * t), 5.0 * np.cos(2 * np.pi * 7 * t) + 2.0])
    noisy = noise.add_noise(clean, snr_db, rng)
    # Independent measurement: power ratio of the clean signal to the added part.
    added = noisy - clean
    measured = 10 * np.log10(np.mean(clean**2, axis=1) / np.mean(added**2, axis=1))
    # measured 0.025 dB off (one draw of 200 000 points scatters by 4.34 sqrt(2 / n) = 0.014 dB)
    np.testing.assert_allclose(measured, snr_db, atol=0.06)
    # zero-mean white noise: measured 0.0034 sigma (the mean's scatter is 1 / sqrt(n) = 0.0022)
    assert abs(np.mean(added[0])) < 0.01 * np.std(added[0])


def test_inf_is_unchanged_copy():
    x = np.linspace(0, 1, 50)
    y = noise.add_noise(x, np.inf, np.random.default_rng(0))
    np.testing.assert_array_equal(x, y)
    assert y is not x


def test_per_sample_power():
    rng = np.random.default_rng(2)
    clean = np.vstack([np.ones(100_000), 10 * np.ones(100_000)])
    noisy = noise.add_noise(clean, 0.0, rng)
    # measured 0.0028 relative (the scatter of a std of n points: 1 / sqrt(2 n) = 0.0022)
    np.testing.assert_allclose(np.std(noisy - clean, axis=1), [1.0, 10.0], rtol=0.008)


@pytest.mark.parametrize("bad", [np.nan, -np.inf, "loud", None])
def test_bad_snr(bad):
    with pytest.raises(ValueError, match="snr_db"):
        noise.add_noise(np.ones(10), bad, np.random.default_rng(0))


def test_bad_signal():
    with pytest.raises(ValueError, match="signal"):
        noise.add_noise(np.array([1.0, np.nan, 2.0]), 3.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="signal"):
        noise.add_noise(np.ones((2, 2, 5)), 3.0, np.random.default_rng(0))
