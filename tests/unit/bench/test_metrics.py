"""PSNR on display-referred values, and the correction for a noisy reference."""

import math

import numpy as np
import pytest

from srssis.stream.display import to_display
from srssis.bench.metrics import MIN_MSE, display_float, mse, psnr, psnr_noise_corrected

RNG = np.random.default_rng(1234)
SHAPE = (200, 200, 3)


def _clean():
    # a smooth image well inside (0, 1): additive noise never clips
    y, x = np.mgrid[0:SHAPE[0], 0:SHAPE[1]] / SHAPE[0]
    base = 0.5 + 0.2 * np.sin(6 * x) * np.cos(4 * y)
    return np.repeat(base[..., None], 3, axis=2) * np.array([1.0, 0.9, 0.8])


def test_psnr_of_a_known_noise_level():
    clean = _clean()
    for sigma, expected in ((0.01, 40.0), (0.1, 20.0), (0.0316, 30.0)):
        noisy = clean + RNG.normal(0, sigma, SHAPE)
        assert psnr(noisy, clean) == pytest.approx(expected, abs=0.1)


def test_psnr_identical_is_inf_and_symmetric():
    a = _clean()
    b = a + RNG.normal(0, 0.05, SHAPE)
    assert psnr(a, a) == math.inf
    assert psnr(a, b) == psnr(b, a)


def test_psnr_data_range():
    a8 = RNG.integers(0, 256, SHAPE).astype(np.uint8)
    b8 = np.clip(a8.astype(int) + RNG.integers(-3, 4, SHAPE), 0, 255).astype(np.uint8)
    # uint8 does not wrap: computed in float64
    assert psnr(a8, b8, data_range=255) == pytest.approx(psnr(a8 / 255, b8 / 255), abs=1e-9)
    assert mse(a8, b8) > 0


def test_shape_mismatch_raises():
    with pytest.raises(ValueError, match="shape"):
        psnr(np.zeros((4, 4, 3)), np.zeros((4, 5, 3)))


def test_noise_correction_recovers_the_clean_psnr():
    truth = _clean()
    estimate = truth + RNG.normal(0, 0.01, SHAPE)  # 40 dB against the truth
    refs = [truth + RNG.normal(0, 0.02, SHAPE) for _ in range(2)]  # a noisy reference, twice
    clean_psnr = psnr(estimate, truth)
    measured = psnr(estimate, refs[0])
    assert measured < clean_psnr - 6  # the reference's noise dominates the measurement
    noise_variance = mse(refs[0], refs[1]) / 2  # what noise_ceiling reports
    assert noise_variance == pytest.approx(0.02**2, rel=0.02)
    corrected = psnr_noise_corrected(estimate, refs[0], noise_variance)
    assert corrected == pytest.approx(clean_psnr, abs=0.5)
    assert psnr_noise_corrected(estimate, refs[0], 0.0) == measured


def test_noise_correction_is_floored():
    a = _clean()
    b = a + RNG.normal(0, 0.01, SHAPE)
    assert psnr_noise_corrected(a, b, 1.0) == pytest.approx(10 * math.log10(1 / MIN_MSE))
    assert math.isfinite(psnr_noise_corrected(a, a, 0.0))
    with pytest.raises(ValueError):
        psnr_noise_corrected(a, b, -1e-3)
    with pytest.raises(ValueError):
        psnr_noise_corrected(a, b, float("nan"))


def test_display_float_is_the_client_display_in_unit_range():
    radiance = np.concatenate([np.linspace(0, 20, 300), [-1.0, 1e6]]).reshape(-1, 1, 1).repeat(3, axis=2)
    d = display_float(radiance)
    assert d.dtype == np.float64 and d.shape == radiance.shape
    assert np.array_equal(d * 255, to_display(radiance).astype(np.float64))
    assert d.min() == 0.0 and d.max() <= 1.0
    assert np.all(np.diff(d[:300, 0, 0]) >= 0)  # monotone in radiance
