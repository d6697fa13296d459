"""The work the client skips (params.conditional: the outer ring stopped once it can no longer
outweigh the inner window, the older sample filtered only where it is used) changes no pixel: the
twin's conditional path against its always-on path, on fixed inputs with disocclusions, noisy
normals and depths, and samples from two cameras."""

from dataclasses import replace

import numpy as np
import pytest

from srssis.camera import Camera
from srssis.twin.superres import INNER, OUTER, Params, SampleFrame, ViewBuffers, blend_samples, filter_sample, ring_tap_bound

CAM = Camera.look_at((0.2, 0.1, 3.0), (0, 0, 0), fov=50, aspect=1.0)
MOVED = Camera.look_at((0.6, 0.0, 2.8), (0.1, 0, 0), fov=50, aspect=1.0)


def _plane(cam: Camera, w, h, z):
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    t = np.tan(np.radians(cam.fov) / 2)
    dirs = np.stack([(xs / w * 2 - 1) * t * cam.aspect, (ys / h * 2 - 1) * t, -np.ones_like(xs)], -1) @ cam.matrix[:3, :3].T
    pos = cam.position + dirs * ((z - cam.position[2]) / dirs[..., 2])[..., None]
    depth = -((np.concatenate([pos, np.ones(pos.shape[:2] + (1,))], -1) @ np.linalg.inv(cam.matrix).T)[..., 2])
    return pos, depth


def _sample(cam: Camera, w, h, seed) -> SampleFrame:
    """A wall (z = 0) with a nearer plane (z = 0.5) over its right part, noisy irradiance, normals
    and depths, and holes without geometry."""
    rng = np.random.default_rng(seed)
    wall, d_wall = _plane(cam, w, h, 0.0)
    near, d_near = _plane(cam, w, h, 0.5)
    right = (np.arange(w) >= w * 0.6)[None, :]
    pos = np.where(right[..., None], near, wall)
    depth = np.where(right, d_near, d_wall) * (1 + 0.005 * rng.standard_normal((h, w)))
    normal = np.array([0, 0, 1.0]) + 0.05 * rng.standard_normal((h, w, 3))
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    depth[rng.random((h, w)) < 0.03] = 0.0  # no geometry
    irr = 0.3 + 0.6 * rng.random((h, w, 3)) + 0.5 * right[..., None]
    return SampleFrame(cam, irr, np.concatenate([normal, depth[..., None]], -1).astype(np.float32), np.full(3, 0.5)), pos


def _view(cam: Camera, n, seed) -> ViewBuffers:
    rng = np.random.default_rng(seed)
    wall, _ = _plane(cam, n, n, 0.0)
    near, _ = _plane(cam, n, n, 0.5)
    pos = np.where((np.arange(n) >= n * 0.45)[None, :, None], near, wall)  # the near plane reaches further left
    normal = np.array([0, 0, 1.0]) + 0.03 * rng.standard_normal((n, n, 3))
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return ViewBuffers(position=pos, normal=normal, albedo=np.full((n, n, 3), 0.6), emissive=np.zeros((n, n, 3)),
                       covered=rng.random((n, n)) > 0.02)


PARAMS = [Params(outer=True, outer_distance_px=16), Params(outer=True, outer_weight=0.15, outer_distance_px=24),
          Params(outer=True, normal_floor=0.05, depth_slope=0.0)]


@pytest.mark.parametrize("params", PARAMS)
def test_the_conditional_ring_changes_no_pixel(params):
    sample, _ = _sample(CAM, 40, 40, seed=1)
    view = _view(MOVED, 80, seed=2)
    stats = {}
    irr, cls = filter_sample(view, sample, 2, replace(params, conditional=True), stats=stats)
    full_irr, full_cls = filter_sample(view, sample, 2, replace(params, conditional=False))
    np.testing.assert_array_equal(cls, full_cls)
    np.testing.assert_array_equal(irr, full_irr)
    assert (cls == OUTER).mean() > 0.01 and (cls == INNER).mean() > 0.1  # both paths are exercised
    taps = stats["ring_taps"]
    print(f"ring taps per pixel {taps.mean():.2f} of 16, all 16 on {(taps == 16).mean():.3f}, outer {(cls == OUTER).mean():.3f}")
    assert (taps < 16).mean() > 0.1  # and work was skipped


def test_the_ring_bound_is_the_most_a_tap_weighs():
    assert ring_tap_bound(Params(outer_weight=0.1)) == pytest.approx(0.1, rel=2e-3)
    assert ring_tap_bound(Params(outer_weight=0.1, normal_floor=2.0)) == pytest.approx(0.2, rel=2e-3)


@pytest.mark.parametrize("alpha,interpolate", [(1.0, True), (0.4, True), (0.4, False)])
def test_the_conditional_older_sample_changes_no_pixel(alpha, interpolate):
    older, _ = _sample(MOVED, 40, 40, seed=3)
    newer, _ = _sample(CAM, 40, 40, seed=4)
    view = _view(Camera.look_at((0.9, 0.1, 2.6), (0.2, 0, 0), fov=55, aspect=1.0), 80, seed=5)
    params = Params(outer=True, outer_distance_px=16, interpolate=interpolate)
    stats = {}
    colour, irr, cls = blend_samples(view, older, newer, 2, params, alpha=alpha, stats=stats)
    full = blend_samples(view, older, newer, 2, replace(params, conditional=False), alpha=alpha)
    np.testing.assert_array_equal(colour, full[0])
    np.testing.assert_array_equal(irr, full[1])
    np.testing.assert_array_equal(cls, full[2])
    print(f"alpha {alpha}, interpolate {interpolate}: older sample filtered on {stats['older_fraction']:.3f} of pixels")
    if alpha < 1 and interpolate:
        assert stats["older_fraction"] == 1.0
    else:
        assert stats["older_fraction"] < 0.5
