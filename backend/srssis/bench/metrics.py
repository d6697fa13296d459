"""Image quality metrics on display-referred values in [0, 1] (what the client shows, so like is
compared with like), and the correction for a reference's own Monte Carlo noise.

A reference path-traced with finite spp is noisy. For an estimate a whose error is independent of
the reference's noise, E[(a − ref)²] = E[(a − truth)²] + Var(ref): the measured MSE exceeds the
true one by the reference's per-pixel noise variance, which two independently seeded references
estimate as MSE(ref₁, ref₂) / 2 (see srssis.bench.references.noise_ceiling).
"""

from __future__ import annotations

import math

import numpy as np

from srssis.stream.display import to_display

MIN_MSE = 1e-10  # floor of a noise-corrected MSE: 100 dB on [0, 1]


def display_float(radiance: np.ndarray) -> np.ndarray:
    """Linear radiance → the 8-bit sRGB the client displays (srssis.stream.display.to_display), as float64
    in [0, 1]."""
    return to_display(radiance).astype(np.float64) / 255.0


def mse(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    return float(np.mean((a - b) ** 2))


def psnr_from_mse(value: float, data_range: float = 1.0) -> float:
    return math.inf if value <= 0 else 10.0 * math.log10(data_range**2 / value)


def psnr(a: np.ndarray, b: np.ndarray, data_range: float = 1.0) -> float:
    """Peak signal-to-noise ratio in dB (inf for identical images)."""
    return psnr_from_mse(mse(a, b), data_range)


def psnr_noise_corrected(a: np.ndarray, b: np.ndarray, noise_variance: float, data_range: float = 1.0,
                         min_mse: float = MIN_MSE) -> float:
    """PSNR of a against the noise-free image that the noisy reference b estimates: the MSE less
    b's per-pixel noise variance (in the same units as a and b), floored at min_mse. The result is
    an estimate; where the corrected MSE is close to the floor it says only "at the ceiling"."""
    if not (noise_variance >= 0 and math.isfinite(noise_variance)):
        raise ValueError(f"noise_variance must be finite and >= 0, not {noise_variance}")
    return psnr_from_mse(max(mse(a, b) - noise_variance, min_mse), data_range)


def ssim(a: np.ndarray, b: np.ndarray, data_range: float = 1.0) -> float:
    """Structural similarity (scikit-image, Gaussian-weighted as Wang et al.), over RGB."""
    from skimage.metrics import structural_similarity

    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    return float(structural_similarity(a, b, data_range=data_range, channel_axis=-1, gaussian_weights=True,
                                       sigma=1.5, use_sample_covariance=False))


def flip(reference: np.ndarray, test: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean LDR-FLIP error (NVIDIA's flip-evaluator, 67 pixels per degree) and its per-pixel map,
    for display-referred sRGB images in [0, 1]."""
    import flip_evaluator

    ref = np.ascontiguousarray(np.clip(reference, 0, 1), np.float32)
    tst = np.ascontiguousarray(np.clip(test, 0, 1), np.float32)
    if ref.shape != tst.shape:
        raise ValueError(f"images differ in shape: {ref.shape} vs {tst.shape}")
    error_map, mean, _ = flip_evaluator.evaluate(ref, tst, "LDR", inputsRGB=True, applyMagma=False)
    return float(mean), np.asarray(error_map)
