"""Table 1 at the live spp: the spp of native at equal server time, and the approach poses."""

import math

import numpy as np
import pytest

from srssis.bench import live
from srssis.bench.outer import translated
from srssis.camera import Camera


@pytest.mark.parametrize("scale,expected", [(2, 4), (3, 2), (4, 1), (6, 1)])
def test_equal_time_spp_spends_the_samples_path_samples(scale, expected):
    side = math.ceil(128 / scale)  # the bench's sample size at 128² display
    assert live.equal_time_spp(side * side, 128 * 128, 16) == expected


def test_equal_time_spp_is_exact_where_it_divides_and_never_below_one():
    assert live.equal_time_spp(64 * 64, 128 * 128, 256) == 64  # 64² × 256 = 128² × 64 path samples
    assert live.equal_time_spp(16 * 16, 256 * 256, 16) == 1  # 1/16 spp rounds to 0: at least 1
    assert live.equal_time_spp(100, 100, 16) == 16


def test_the_approach_poses_come_from_the_cameras_left():
    camera = Camera.look_at((0, 1, 3), (0, 1, 0))
    right = camera.matrix[:3, 0]
    moved = translated(camera, -3 * live.STEP_M, 0.0)
    np.testing.assert_allclose(moved.position - camera.position, -0.375 * right, atol=1e-12)
    np.testing.assert_allclose(moved.forward, camera.forward, atol=1e-12)
