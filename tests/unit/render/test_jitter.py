"""The jitter of resting samples (srssis.render.jitter) and its place in the camera contract."""

import numpy as np
import pytest
from pydantic import ValidationError

from srssis.camera import Camera, project
from srssis.render import jitter


@pytest.mark.parametrize("k", [1, 2, 3, 4, 6])
def test_a_cycle_lands_once_on_every_display_pixel_of_a_texel(k):
    offsets = jitter.sequence(k)
    assert len(offsets) == k * k == len(set(offsets))
    cells = {(round((x + 0.5) * k - 0.5), round((y + 0.5) * k - 0.5)) for x, y in offsets}
    assert cells == {(a, b) for a in range(k) for b in range(k)}
    assert all(-0.5 < v < 0.5 for o in offsets for v in o)


def test_the_first_offsets_are_spread_over_the_texel():
    first = np.array(jitter.sequence(4)[:4])
    assert len({x > 0 for x in first[:, 0]}) == 2 and len({y > 0 for y in first[:, 1]}) == 2  # both halves, both axes
    assert jitter.offset(17, 4) == jitter.sequence(4)[1]  # cycles
    assert jitter.offset(5, 2.4) == jitter.sequence(2)[1]  # a fractional magnification rounds


def test_a_jittered_projection_moves_points_by_the_jitter():
    cam = Camera.look_at((0, 0, 3), (0, 0, 0), aspect=4 / 3)
    points = np.array([[0.1, 0.2, 0.0], [-0.5, 0.3, -1.0]])
    plain = project(cam, points, 64, 48)
    moved = project(cam.with_jitter((0.25, -0.375)), points, 64, 48)
    np.testing.assert_allclose(moved[:, :2], plain[:, :2] - [0.25, -0.375], atol=1e-9)
    np.testing.assert_allclose(moved[:, 2], plain[:, 2])


@pytest.mark.parametrize("bad", [[0.6, 0], [0, float("nan")], [0.1], [0, 0, 0]])
def test_a_jitter_out_of_its_range_is_refused(bad):
    state = Camera.look_at((0, 0, 3), (0, 0, 0)).model_dump()
    with pytest.raises(ValidationError):
        Camera(**state, jitter=bad)


def test_an_unjittered_camera_dumps_as_before():
    cam = Camera.look_at((0, 0, 3), (0, 0, 0))
    assert "jitter" not in cam.model_dump() and "jitter" in cam.with_jitter((0.25, 0)).model_dump()


@pytest.mark.parametrize("k, expected", [(1, 1.0), (2, 0.5), (2.5, 1 / 3), (4, 0.25)])
def test_a_grids_footprint_is_one_display_pixel(k, expected):
    assert jitter.footprint(k) == pytest.approx(expected)
