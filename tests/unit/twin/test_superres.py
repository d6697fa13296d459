"""The NumPy twin of the client's super-resolution on synthetic inputs (no browser)."""

import numpy as np
import pytest

from srssis.camera import Camera, project
from srssis.twin.superres import (INNER, NONE, OUTER, Params, SampleFrame, ViewBuffers, window_gaussian, blend_samples, filter_sample,
                                  oct_decode, oct_encode, outer_offsets, pack_sample)


def _wall_sample(cam: Camera, w, h, irradiance_fn, z=0.0):
    """A sample of the plane z = `z` (normal +Z) seen by cam: G-buffer and irradiance, rows up."""
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    view = np.linalg.inv(cam.matrix)
    t = np.tan(np.radians(cam.fov) / 2)
    dirs_cam = np.stack([(xs / w * 2 - 1) * t * cam.aspect, (ys / h * 2 - 1) * t, -np.ones_like(xs)], -1)
    dirs = dirs_cam @ cam.matrix[:3, :3].T
    s = (z - cam.position[2]) / dirs[..., 2]
    pos = cam.position + dirs * s[..., None]
    depth = -((np.concatenate([pos, np.ones(pos.shape[:2] + (1,))], -1) @ view.T)[..., 2])
    g = np.concatenate([np.broadcast_to([0, 0, 1.0], pos.shape), depth[..., None]], -1).astype(np.float32)
    return SampleFrame(camera=cam, irradiance=irradiance_fn(pos), gbuffer=g, mean_irradiance=np.full(3, 0.5)), pos


def _view_of(pos, albedo=0.5):
    h, w = pos.shape[:2]
    return ViewBuffers(position=pos, normal=np.broadcast_to([0, 0, 1.0], pos.shape), albedo=np.full((h, w, 3), albedo),
                       emissive=np.zeros((h, w, 3)), covered=np.ones((h, w), bool))


CAM = Camera.look_at((0.2, 0.1, 3.0), (0, 0, 0), fov=50, aspect=1.0)


def _half(x: float) -> float:
    """The irradiance as the shader reads it from the sample pack (a half float)."""
    return float(np.float16(x))


def test_constant_irradiance_is_reproduced_exactly():
    sample, _ = _wall_sample(CAM, 40, 40, lambda p: np.full(p.shape, 0.7))
    _, pos = _wall_sample(CAM, 80, 80, lambda p: np.zeros(p.shape))
    irr, cls = filter_sample(_view_of(pos), sample, 2, Params())
    inside = cls != NONE
    assert inside.mean() > 0.95
    np.testing.assert_allclose(irr[inside], _half(0.7), rtol=1e-12)


def test_smooth_irradiance_is_interpolated_closely():
    ramp = lambda p: np.repeat((0.5 + 0.2 * p[..., :1]), 3, axis=-1)
    sample, _ = _wall_sample(CAM, 40, 40, ramp)
    _, pos = _wall_sample(CAM, 160, 160, lambda p: np.zeros(p.shape))
    irr, cls = filter_sample(_view_of(pos), sample, 4, Params())
    inner = cls == INNER
    assert inner.mean() > 0.9
    assert np.abs(irr[inner] - ramp(pos)[inner]).max() < 0.01


def test_window_weight_reaches_zero_at_the_window_edge():
    assert window_gaussian(np.array([1.5]), 0.8)[0] == pytest.approx(0.0, abs=1e-15)
    assert window_gaussian(np.array([0.0]), 0.8)[0] > 0.5


def test_outer_ring_engages_only_where_the_inner_window_fails():
    """A disocclusion: the view sees a nearer plane where the sample saw the wall behind it; the
    sample saw that nearer plane only further right, within the ring's reach."""
    wall, _ = _wall_sample(CAM, 40, 40, lambda p: np.full(p.shape, 0.3))
    near, _ = _wall_sample(CAM, 40, 40, lambda p: np.full(p.shape, 0.9), z=0.5)
    sample = SampleFrame(CAM, wall.irradiance.copy(), wall.gbuffer.copy(), wall.mean_irradiance)
    sample.irradiance[:, 24:], sample.gbuffer[:, 24:] = near.irradiance[:, 24:], near.gbuffer[:, 24:]
    _, pos_wall = _wall_sample(CAM, 80, 80, lambda p: np.zeros(p.shape))
    _, pos_near = _wall_sample(CAM, 80, 80, lambda p: np.zeros(p.shape), z=0.5)
    pos = np.where(np.arange(80)[None, :, None] >= 32, pos_near, pos_wall)  # the near plane reaches further left
    irr, cls = filter_sample(_view_of(pos), sample, 2, Params(outer_weight=0.1, outer_distance_px=16))
    assert (cls[:, :24] == INNER).all()  # well-seen wall: the inner window wins
    np.testing.assert_allclose(irr[:, :24], _half(0.3), rtol=1e-9)
    disoccluded = cls[10:70, 34:44]  # near-plane pixels over sample texels of the wall, within reach
    assert (disoccluded == OUTER).mean() > 0.9
    assert irr[10:70, 34:44][disoccluded == OUTER].mean() > 0.6  # pulled toward the near plane's 0.9


def test_outer_offsets_scale_with_magnification():
    p = Params()
    assert np.abs(outer_offsets(2, p)).sum(1).max() == 16
    assert np.abs(outer_offsets(4, p)).sum(1).max() == 8
    assert len(outer_offsets(6, p)) == 16


def test_the_sample_pack_keeps_normals_within_a_few_thousandths_of_a_degree():
    rng = np.random.default_rng(0)
    n = rng.standard_normal((5000, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    np.testing.assert_allclose(oct_decode(oct_encode(n)), n, atol=1e-12)  # exact without quantization
    g = np.concatenate([n, rng.random((5000, 1)) + 0.5], -1).astype(np.float32).reshape(50, 100, 4)
    irradiance = rng.random((50, 100, 3)) * 10 + 1e-3
    packed = pack_sample(SampleFrame(CAM, irradiance, g))
    a, b = packed.gbuffer[..., :3], g[..., :3].astype(np.float64)
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1)))
    assert angle.max() < 5e-3
    np.testing.assert_array_equal(packed.gbuffer[..., 3], g[..., 3])  # depth as it was
    assert np.abs(packed.irradiance / irradiance - 1).max() <= 2.0**-11  # a half float's rounding


def test_interpolation_and_fallbacks():
    old, _ = _wall_sample(CAM, 20, 20, lambda p: np.full(p.shape, 0.2))
    new, _ = _wall_sample(CAM, 20, 20, lambda p: np.full(p.shape, 0.6))
    _, pos = _wall_sample(CAM, 40, 40, lambda p: np.zeros(p.shape))
    view = _view_of(pos, albedo=1.0)
    colour, irr, _ = blend_samples(view, old, new, 2, Params(interpolate=True), alpha=0.25)
    np.testing.assert_allclose(irr[20, 20], _half(0.2) * 0.75 + _half(0.6) * 0.25)
    _, irr_off, _ = blend_samples(view, old, new, 2, Params(interpolate=False), alpha=0.25)
    np.testing.assert_allclose(irr_off[20, 20], _half(0.6))
    # a point outside both samples' frusta takes the newer sample's mean irradiance
    far = _view_of(np.full((2, 2, 3), [50.0, 0.0, 0.0]))
    _, irr_far, cls = blend_samples(far, old, new, 2, Params())
    assert (cls == NONE).all()
    np.testing.assert_allclose(irr_far, 0.5)
