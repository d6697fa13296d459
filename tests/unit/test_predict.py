"""Sampling where the camera will be (srssis.predict): exact at rest, exact on a path of constant
linear and angular velocity, the last pose where there is no motion to trust, a FOV margin that
grows with the turn, a zoom held as the motion is."""

import math

import numpy as np
import pytest

from srssis.camera import Camera
from srssis.predict import FOV_MARGIN, MAX_HORIZON_MS, MIN_FOV, PosePredictor


def _on_path(t_ms: float, speed=(0.002, 0.0, -0.001), yaw_deg_per_ms=0.09, fov=50.0) -> Camera:
    """A camera moving at constant velocity and turning about y at a constant rate."""
    yaw = math.radians(yaw_deg_per_ms * t_ms)
    eye = np.array([0.0, 1.5, 3.0]) + np.array(speed) * t_ms
    forward = np.array([-math.sin(yaw), 0.0, -math.cos(yaw)])
    return Camera.look_at(eye, eye + forward, fov=fov)


def _predictor(times, **kw) -> PosePredictor:
    predictor = PosePredictor(**kw)
    for t in times:
        predictor.add(t, _on_path(t))
    return predictor


def test_a_camera_at_rest_is_predicted_exactly_where_it_is():
    still = PosePredictor()
    pose = _on_path(0.0)
    still.add(0.0, pose)
    assert still.predict(120.0) == pose  # one pose: no motion
    still.add(33.0, pose)
    assert still.predict(120.0) == pose  # the same pose again: zero velocity
    m = pose.matrix.copy()
    m[:3, 3] += 1e-7  # the page's orbit controls re-derive its camera: float noise, no motion
    noisy = pose.model_copy(update={"matrixWorld": m.T.ravel().tolist()})
    still.add(50.0, noisy)
    assert still.predict(300.0) == noisy
    assert PosePredictor().predict(100.0) is None


def test_constant_motion_is_extrapolated_exactly():
    predictor = _predictor([0.0, 33.0, 66.0], fov_margin=0.0)
    got, want = predictor.predict(150.0), _on_path(66.0 + 150.0)
    np.testing.assert_allclose(got.matrix, want.matrix, atol=1e-9)
    assert got.fov == want.fov  # no margin asked for
    assert predictor.predict(0.0) == _on_path(66.0)
    widened = _predictor([0.0, 33.0, 66.0]).predict(150.0)  # the default margin: the same pose, a wider FOV
    np.testing.assert_allclose(widened.matrix, want.matrix, atol=1e-9)
    assert widened.fov == pytest.approx(want.fov + FOV_MARGIN * 0.09 * 150.0)


def test_no_motion_is_trusted_across_a_long_gap_or_a_clock_that_goes_back_and_the_horizon_is_bounded():
    assert _predictor([0.0, 400.0]).predict(100.0) == _on_path(400.0)  # rested, then moved: no velocity yet
    assert _predictor([50.0, 10.0]).predict(100.0) == _on_path(10.0)  # time went back: start again
    far = _predictor([0.0, 33.0]).predict(10 * MAX_HORIZON_MS)
    np.testing.assert_allclose(far.matrix, _on_path(33.0 + MAX_HORIZON_MS).matrix, atol=1e-9)


@pytest.mark.parametrize("margin", [0.5, 1.0])
def test_the_fov_margin_grows_with_the_turn_and_is_capped(margin):
    predictor = _predictor([0.0, 33.0], fov_margin=margin, max_margin_deg=20.0)
    turn = 0.09 * 100.0  # degrees turned in a 100 ms horizon
    assert predictor.predict(100.0).fov == pytest.approx(50.0 + margin * turn)
    assert predictor.predict(MAX_HORIZON_MS).fov == pytest.approx(50.0 + 20.0)  # capped (45° turned)
    straight = PosePredictor(fov_margin=margin)
    straight.add(0.0, _on_path(0.0, yaw_deg_per_ms=0.0))
    straight.add(33.0, _on_path(33.0, yaw_deg_per_ms=0.0))
    assert straight.predict(100.0).fov == 50.0  # no turn, no margin


def test_a_zoom_is_extrapolated_with_the_pose_and_bounded():
    """A camera whose FOV widens at a constant rate (the bench paths' keyframes change it): the
    sample takes the FOV the display will have, not the last one, which left a border unseen."""
    zoom = 0.005  # degrees of FOV per ms
    predictor = PosePredictor(fov_margin=0.0)
    for t in (0.0, 33.0):
        predictor.add(t, _on_path(t, fov=50.0 + zoom * t))
    got, want = predictor.predict(200.0), _on_path(233.0, fov=50.0 + zoom * 233.0)
    np.testing.assert_allclose(got.matrix, want.matrix, atol=1e-9)
    assert got.fov == pytest.approx(want.fov)
    only_zoom = PosePredictor()
    for t in (0.0, 33.0):
        only_zoom.add(t, _on_path(0.0, yaw_deg_per_ms=0.0, fov=50.0 - 0.15 * t))  # no move, no turn: zooming in
    assert only_zoom.predict(100.0).fov == pytest.approx(50.0 - 0.15 * 133.0)
    assert only_zoom.predict(MAX_HORIZON_MS).fov == MIN_FOV  # bounded below, as above by MAX_FOV
    wide = PosePredictor()
    for t in (0.0, 33.0):
        wide.add(t, _on_path(t, yaw_deg_per_ms=0.0, fov=160.0 + 0.01 * t))  # the schema allows up to 170
    assert wide.predict(100.0).fov == pytest.approx(160.33)  # its own FOV kept, no wider guess than that
    with_margin = PosePredictor(fov_margin=1.0)
    for t in (0.0, 33.0):
        with_margin.add(t, _on_path(t, fov=50.0 + zoom * t))
    assert with_margin.predict(100.0).fov == pytest.approx(50.0 + zoom * 133.0 + 0.09 * 100.0)  # the margin on top
