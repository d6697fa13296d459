"""The display transform both halves share."""

import numpy as np

from srssis.stream.display import linear_to_srgb, to_display, tonemap


def test_tonemap_is_monotonic_and_bounded():
    x = np.linspace(0, 50, 1000)
    y = tonemap(x)
    assert np.all(np.diff(y) >= 0) and y[0] == 0 and y[-1] <= 1


def test_non_finite_radiance_gives_defined_bytes():
    out = to_display(np.array([[[np.inf, np.nan, -np.inf]]]))
    assert out.tolist() == [[[255, 0, 0]]]


def test_srgb_transfer_matches_its_definition():
    assert linear_to_srgb(np.array([0.0031308]))[0] == np.float64(12.92 * 0.0031308)
    assert abs(linear_to_srgb(np.array([0.5]))[0] - (1.055 * 0.5 ** (1 / 2.4) - 0.055)) < 1e-12
