"""The flicker metric (srssis.bench.flicker.frame_change): the mean absolute change between
successive frames."""

import math

import numpy as np
import pytest

from srssis.bench.flicker import frame_change


def test_identical_frames_do_not_flicker():
    frame = np.random.default_rng(0).random((16, 16, 3))
    assert frame_change([frame] * 5) == 0.0


def test_alternating_frames_change_by_their_difference():
    a, b = np.zeros((8, 8, 3)), np.full((8, 8, 3), 0.25)
    assert frame_change([a, b, a, b]) == pytest.approx(0.25)
    assert frame_change([a, b, b]) == pytest.approx(0.125)  # one pair changed, one did not


def test_independent_noise_changes_by_its_expected_absolute_difference():
    """Frames = one image + independent N(0, σ²) noise: E|X − Y| = 2σ / √π for X, Y independent."""
    rng = np.random.default_rng(1)
    base, sigma = rng.random((64, 64, 3)), 0.05
    frames = [base + rng.normal(0, sigma, base.shape) for _ in range(6)]
    assert frame_change(frames) == pytest.approx(2 * sigma / math.sqrt(math.pi), rel=0.02)


def test_it_needs_two_frames():
    with pytest.raises(ValueError):
        frame_change([np.zeros((2, 2, 3))])
