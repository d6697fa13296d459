"""Temporal accumulation on rendered samples: a wall with a box before it, a camera at rest and one
that moves sideways (the box uncovers part of the wall)."""

import numpy as np
import pytest

from scene_fixtures import quad
from srssis.camera import Camera, project, view_depth, window_to_image
from srssis.render import accumulate
from srssis.render.accumulate import History, blend, reproject
from srssis.render.sampler import Sampler
from srssis.scene.builders.gltf_builder import GltfBuilder

W, H = 48, 36


@pytest.fixture(scope="module")
def sampler(tmp_path_factory):
    b = GltfBuilder()
    grey = b.add_material("grey", base_color=(0.7, 0.7, 0.7))
    red = b.add_material("red", base_color=(0.8, 0.2, 0.2))
    glow = b.add_material("glow", base_color=(0, 0, 0), emissive=(4.0, 4.0, 4.0))
    b.add_mesh("wall", *quad((-3, -2, -2), (6, 0, 0), (0, 4, 0)), material=grey)
    b.add_mesh("floor", *quad((-3, -2, 2), (6, 0, 0), (0, 0, -4)), material=grey)
    b.add_mesh("box", *quad((-0.5, -0.5, 0), (1, 0, 0), (0, 1, 0)), material=red)
    b.add_mesh("lamp", *quad((-1, 1.9, 1), (2, 0, 0), (0, 0, -2)), material=glow)
    path = tmp_path_factory.mktemp("scene") / "acc.glb"
    path.write_bytes(b.to_glb())
    return Sampler(path)


def camera(x=0.0):
    return Camera.look_at((x, 0, 3), (x, 0, -2), fov=60, aspect=W / H)


def test_a_resting_camera_accumulates_the_exact_progressive_average(sampler):
    samples, history = [], None
    for seed in range(4):
        s = sampler.render(camera(), W, H, spp=4, seed=seed)
        if history is not None:
            s.prior = reproject(history, s.camera, s.position, s.normal, s.valid)
        samples.append(s)
        history = History.of(s)
    last = samples[-1]
    centred = last.valid & last.hit  # a texel valid only by a jittered path's hit has no position to carry history
    assert np.array_equal(last.accumulated[1][centred], np.full(centred.sum(), 16.0, np.float32))
    mean = np.mean([s.raw_irradiance for s in samples], axis=0)
    np.testing.assert_allclose(last.accumulated[0][centred], mean[centred], atol=1e-5, rtol=1e-5)


def _expected_rejection(history: History, new) -> np.ndarray:
    """Brute force, pixel by pixel: a pixel has no history where none of the four history texels
    around its projection is valid, at its depth (depth_tolerance) and facing its way."""
    s = accumulate.settings()
    h, w = history.valid.shape
    rejected = np.zeros(new.valid.shape, bool)
    for y, x in zip(*np.nonzero(new.valid & new.hit)):
        p = new.position[y, x].astype(np.float64)
        u, v = window_to_image(project(history.camera, p, w, h)[:2], h) - 0.5
        want = float(view_depth(history.camera, p))
        ok = False
        for r in (int(np.floor(v)), int(np.floor(v)) + 1):
            for c in (int(np.floor(u)), int(np.floor(u)) + 1):
                if 0 <= r < h and 0 <= c < w and history.valid[r, c]:
                    close = abs(history.depth[r, c] - want) <= s["depth_tolerance"] * want
                    facing = history.normal[r, c] @ new.normal[y, x] >= s["normal_cos"]
                    ok |= bool(close and facing)
        rejected[y, x] = not ok
    return rejected


def test_a_moved_camera_resets_history_exactly_where_the_depth_test_fails(sampler):
    before = sampler.render(camera(0.0), W, H, spp=8, seed=1)
    after = sampler.render(camera(0.6), W, H, spp=8, seed=2)
    history = History.of(before)
    prior = reproject(history, after.camera, after.position, after.normal, after.valid)
    rejected = _expected_rejection(history, after)
    uncovered = rejected & after.valid & (np.abs(after.position[..., 2] + 2) < 1e-3)  # wall pixels the box hid
    assert uncovered.sum() >= 10, "the move must uncover some of the wall"
    centred = after.valid & after.hit
    assert np.array_equal(prior.length[centred] == 0, rejected[centred])
    assert np.all(prior.irradiance[rejected] == 0)
    acc, length = blend(after.raw_irradiance, after.valid, after.spp, prior)
    assert np.all(length[uncovered] == after.spp)  # only its own paths where the box stood
    kept = centred & ~rejected
    assert np.all(length[kept] > after.spp) and np.all(length <= after.spp + accumulate.settings()["max_history_spp"])


def test_history_counts_for_at_most_max_history_spp(sampler):
    s = sampler.render(camera(), W, H, spp=4, seed=3)
    history = History.of(s)
    long = History(history.camera, history.irradiance, np.full_like(history.length, 1e6), history.depth,
                   history.normal, history.valid)
    prior = reproject(long, s.camera, s.position, s.normal, s.valid)
    assert prior.length.max() == accumulate.settings()["max_history_spp"]


def test_a_moved_camera_counts_history_for_at_most_motion_history_spp_and_a_jittered_one_is_at_rest(sampler):
    s = sampler.render(camera(), W, H, spp=4, seed=3)
    history = History.of(s)
    long = History(history.camera, history.irradiance, np.full_like(history.length, 1e6), history.depth,
                   history.normal, history.valid)
    moved = sampler.render(camera(0.05), W, H, spp=4, seed=4)
    cap = accumulate.settings()["motion_history_spp"]
    assert cap < accumulate.settings()["max_history_spp"]
    assert reproject(long, moved.camera, moved.position, moved.normal, moved.valid).length.max() == cap
    assert not accumulate.at_rest(long, camera().model_copy(update={"fov": 61.0}))
    assert accumulate.at_rest(long, camera().with_jitter((0.25, -0.25)))
    assert accumulate.history_cap(long, camera().with_jitter((0.25, -0.25))) == accumulate.settings()["max_history_spp"]


def test_invalid_pixels_have_no_history_and_no_nan(sampler):
    s = sampler.render(Camera.look_at((0, 0, 3), (0, 3, -2), fov=60, aspect=W / H), W, H, spp=4, seed=4)  # sky above
    assert (~s.valid).any()
    history = History.of(s)
    prior = reproject(history, s.camera, s.position, s.normal, s.valid)
    acc, length = blend(s.raw_irradiance, s.valid, s.spp, prior)
    assert np.all(np.isfinite(acc)) and np.all(acc[~s.valid] == 0) and np.all(length[~s.valid] == 0)


def test_the_renderer_carries_history_into_a_new_view_and_keeps_it_while_refining(sampler):
    from srssis.render.service import LocalRenderer, SampleJob

    renderer = LocalRenderer(sampler_factory=lambda path: sampler)
    path = str(sampler.scene.path)
    first = renderer.sample(SampleJob(path, camera(0.0), W, H, 4, seed=1, denoise="oidn"))
    moved = renderer.sample(SampleJob(path, camera(0.2), W, H, 4, seed=2, denoise="oidn"), history=History.of(first))
    assert moved.prior is not None and moved.history_spp > 4 and moved.denoise_ms > 0
    refined = renderer.sample(SampleJob(path, moved.camera, W, H, 4, seed=3, denoise="oidn"), previous=moved)
    assert refined.prior is moved.prior and refined.spp == 8
    centred = refined.valid & refined.hit
    acc, length = refined.accumulated
    want = (refined.raw_irradiance * 8 + moved.prior.irradiance * moved.prior.length[..., None]) / (8 + moved.prior.length[..., None])
    np.testing.assert_allclose(acc[centred], want[centred], rtol=1e-5, atol=1e-6)
    assert np.array_equal(length[centred], 8 + moved.prior.length[centred])
