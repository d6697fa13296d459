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


def _row(method, psnr, scale=2.0, scene="room", **extra):
    return {"scene": scene, "pose": "default", "width": 64, "height": 64, "scale": scale, "method": method, "psnr": psnr, **extra}


def test_the_one_sample_bound_sets_each_live_gain_beside_what_one_sample_at_rest_gives():
    from srssis.bench.report import live_tables
    from srssis.bench.rows import ACCUMULATED, DENOISED, JITTERED, SRSSIS

    live_rows = [_row(SRSSIS, 22.0), _row(ACCUMULATED, 25.5), _row(SRSSIS, 21.0, scale=4.0), _row(ACCUMULATED, 23.0, scale=4.0),
                 _row(SRSSIS, 30.0, scene="cornell")]  # cornell has no Table 1 row at rest: left out
    rest = [_row(SRSSIS, 26.0), _row(DENOISED, 26.5), _row(JITTERED, 29.0), _row(SRSSIS, 24.0, scale=4.0),
            _row(SRSSIS, 40.0, width=128)]  # another size is another view
    gains = live_tables.one_sample_gains(live_rows, {"quality": rest})
    assert [(g["scene"], g["scale"]) for g in gains] == [("room", 2.0), ("room", 4.0)]
    assert gains[0]["accumulated"] == pytest.approx(3.5) and gains[0]["one_sample"] == pytest.approx(4.5)  # the denoised one
    assert gains[0]["cycle"] == pytest.approx(7.0)
    assert gains[1]["one_sample"] == pytest.approx(3.0) and math.isnan(gains[1]["cycle"])
    table = "\n".join(live_tables.one_sample_bound(live_rows, {"quality": rest}))
    assert "| mean | — | ×4 | 21.00 | +2.00 | +3.00 | — |" in table, table
    assert live_tables.one_sample_bound(live_rows, {"quality": []}) == []
