"""The display history's twin (srssis.twin.history) on a synthetic scene: a plane seen by a pinhole
camera, its irradiance a field with sharp edges, the samples' and the display's buffers traced
exactly."""

import numpy as np
import pytest

from srssis.camera import Camera, projection_matrix
from srssis.render import jitter
from srssis.twin import history
from srssis.twin.superres import SampleFrame, ViewBuffers

W, H, K = 64, 48, 4


def _field(p: np.ndarray) -> np.ndarray:
    """Stripes with hard edges, three channels."""
    s = np.where(np.sin(2 * np.pi * (p[..., 0] + 0.5 * p[..., 1]) / 0.37) > 0, 1.5, 0.25)
    return np.stack([s, 1.0 + 0 * s, 1.75 - s], -1)


def _trace(cam: Camera, w: int, h: int):
    """World points on the plane z = 0 and normals for the pixel centres of a w × h image of cam,
    rows bottom-up (WebGL's), through its (jittered) projection."""
    x, y = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    ndc = np.stack([2 * x / w - 1, 2 * y / h - 1, np.ones_like(x), np.ones_like(x)], -1)
    inv = np.linalg.inv(projection_matrix(cam, w, h) @ np.linalg.inv(cam.matrix))
    far = ndc @ inv.T
    far = far[..., :3] / far[..., 3:]
    d = far - cam.position
    t = -cam.position[2] / d[..., 2]
    p = cam.position + t[..., None] * d
    return p, np.broadcast_to(np.array([0.0, 0.0, 1.0]), p.shape)


def _sample(cam: Camera) -> SampleFrame:
    w, h = W // K, H // K
    p, n = _trace(cam.with_aspect(w / h), w, h)
    depth = (p - cam.position) @ cam.forward
    return SampleFrame(camera=cam, irradiance=_field(p), gbuffer=np.concatenate([n, depth[..., None]], -1).astype(np.float32))


def _view(cam: Camera) -> ViewBuffers:
    p, n = _trace(cam, W, H)
    zeros = np.zeros_like(p)
    return ViewBuffers(p, n, zeros, zeros, np.ones((H, W), bool))


def test_a_resting_jitter_cycle_converges_to_the_full_resolution_field():
    camera = Camera.look_at((0.2, 0.1, 2.0), (0.0, 0.0, 0.0), fov=50, aspect=W / H)
    view = _view(camera)
    truth = _field(view.position)
    state = None
    raw = {**history.settings(), "spatial_sigma_px": 0}  # the hits as they are (the spatial filter: its own test)
    for offset in jitter.sequence(K):
        state = history.update(state, view, camera, _sample(camera.with_jitter(offset)), K, spp=4)
    assert (state.weight > 0.95 * 4).mean() > 0.99  # one exact hit on every pixel
    alone = history.blend(state, view, np.zeros_like(truth), np.zeros((H, W), bool), spp=4, s=raw)  # no sample saw it: the history alone
    assert np.abs(alone - truth).max(-1).mean() < 1e-3
    blur = np.full_like(truth, 0.9)  # a filter's estimate, counting filter_weight exact hits beside the history's
    mixed = history.blend(state, view, blur, np.ones((H, W), bool), spp=4, s=raw)
    share = raw["filter_weight"] * 4 / (state.weight + raw["filter_weight"] * 4)
    np.testing.assert_allclose(mixed, truth + share[..., None] * (blur - truth), atol=2e-3)
    one = history.update(None, view, camera, _sample(camera), K, spp=4)
    assert (one.weight > 0).mean() < 0.5  # an unjittered sample at x4 lands on no pixel centre but near some


def test_the_history_follows_a_moved_camera_and_rejects_another_surface():
    camera = Camera.look_at((0.0, 0.0, 2.0), (0.0, 0.0, 0.0), fov=50, aspect=W / H)
    view = _view(camera)
    state = history.update(None, view, camera, _sample(camera.with_jitter(jitter.sequence(K)[0])), K, spp=4)
    moved = Camera.look_at((0.1, 0.0, 2.0), (0.1, 0.0, 0.0), fov=50, aspect=W / H)
    mv = _view(moved)
    irr, w = history.lookup(state, mv.position.reshape(-1, 3), mv.normal.reshape(-1, 3))
    assert (w > 0).mean() > 0.02  # the hits the first camera kept, found from the moved one
    flipped = -mv.normal.reshape(-1, 3)  # another surface at the same points
    assert history.lookup(state, mv.position.reshape(-1, 3), flipped)[1].max() == 0


def test_once_the_camera_moved_the_historys_weight_decays_and_a_jitter_grid_keeps_it():
    camera = Camera.look_at((0.0, 0.0, 2.0), (0.0, 0.0, 0.0), fov=50, aspect=W / H)
    view = _view(camera)
    s = history.settings()
    state = None
    for offset in jitter.sequence(K):  # a resting cycle: one exact hit of 4 paths on every pixel
        state = history.update(state, view, camera, _sample(camera.with_jitter(offset)), K, spp=4)
    moved = Camera.look_at((0.05, 0.0, 2.0), (0.05, 0.0, 0.0), fov=50, aspect=W / H)
    mv = _view(moved)
    prior_w = history.lookup(state, mv.position.reshape(-1, 3), mv.normal.reshape(-1, 3))[1].reshape(H, W)
    kept = prior_w > 3.8
    assert kept.mean() > 0.8
    after, undecayed = (history.update(state, mv, moved, _sample(moved), K, spp=4, s=q, moved=True) for q in (s, {**s, "motion_decay": 1.0}))
    own = undecayed.weight - prior_w  # the new sample's own hits, the same either way
    decay = history.prior_decay(K, True, s)
    assert 0 < decay < 1 and history.prior_decay(K, False, s) == 1.0
    np.testing.assert_allclose(after.weight[kept], decay * prior_w[kept] + own[kept], atol=1e-9)
    assert (own[kept] < decay * prior_w[kept]).mean() > 0.5  # the decayed history still outweighs most new hits


def test_a_higher_magnification_s_history_decays_more_slowly_in_motion():
    """A pixel's own hit comes once in a jitter cycle of k² samples: motion_decay at ×2 (and below),
    motion_decay^((2 / k)^power) above, so that its half-life grows as the cycle with power 2."""
    s = {**history.settings(), "motion_decay": 0.5, "motion_decay_power": 2}
    assert [history.prior_decay(k, True, s) for k in (1, 2)] == [0.5, 0.5]
    np.testing.assert_allclose(history.prior_decay(4, True, s), 0.5 ** 0.25)
    half_lives = [np.log(0.5) / np.log(history.prior_decay(k, True, s)) for k in (2, 3, 4, 6)]
    np.testing.assert_allclose(half_lives, [(k / 2) ** 2 for k in (2, 3, 4, 6)])  # samples: a quarter of the cycle's k²
    assert history.prior_decay(4, True, {**s, "motion_decay_power": 0}) == 0.5  # power 0: one decay at every magnification


def test_once_the_camera_moved_a_hit_reaches_further():
    """At rest a texel's hit reaches radius_px (0.75 px) around its centre ray; once the camera
    moved, its samples unjittered, motion_radius_texels of a texel (4 px at x4): weight
    spp (1 - d / r)^2 either way."""
    camera = Camera.look_at((0.0, 0.0, 2.0), (0.0, 0.0, 0.0), fov=50, aspect=W / H)
    view, sample, s = _view(camera), _sample(camera), history.settings()
    pos, nrm = view.position.reshape(-1, 3), view.normal.reshape(-1, 3)
    assert history.hit_radius(K, False, s) == s["radius_px"]
    assert history.hit_radius(K, True, s) == s["motion_radius_texels"] * K > 2 * s["radius_px"]
    assert history.hit_radius(0.5, True, s) == s["radius_px"]  # never less than at rest
    u = history.into_sample(camera, sample.size, pos)[0]
    d = np.linalg.norm((u - (np.floor(u) + 0.5)) * K, axis=1)  # display pixels to the texel's centre ray
    reached = {}
    for moved in (False, True):
        r = history.hit_radius(K, moved, s)
        _, w = history.direct_hits(sample, pos, nrm, K, 4.0, r, s)
        np.testing.assert_allclose(w, 4.0 * np.clip(1 - d / r, 0, None) ** 2, atol=1e-9)
        state = history.update(None, view, camera, sample, K, spp=4, s=s, moved=moved)
        np.testing.assert_allclose(state.weight.ravel(), w, atol=1e-9)
        reached[moved] = (state.weight > 0).mean()
    rest, motion = reached[False], reached[True]
    assert rest < 0.3 and motion > 0.7  # of a x4 texel's 4 x 4 pixels, the 4 nearest its centre at rest, (nearly) all in motion


def test_the_filter_counts_for_more_until_the_jitter_cycle_is_complete():
    s = {**history.settings(), "incomplete_cycle_power": 2, "filter_agreement": 0, "spatial_sigma_px": 0}  # the boost alone
    assert [history.filter_boost(n, 16, s) for n in (0, 1, 4, 8, 15, 16, 17)] == [1.0, 256.0, 16.0, 4.0, (16 / 15) ** 2, 1.0, 1.0]
    assert [history.filter_boost(n, 16, s, moved=True) for n in (0, 1, 4, 15)] == [1.0] * 4  # a moving view's jitter is no cycle
    assert jitter.cells(2.5) == 3 and jitter.cells(1.4) == 1  # rounded half up, as the page counts the cycle (Math.round)
    # one pixel with its exact hit (weight = spp) beside the filter's estimate: mostly the filter while 1 of 4 grids has come
    view = ViewBuffers(np.zeros((1, 1, 3)), np.array([[[0.0, 0.0, 1.0]]]), np.zeros((1, 1, 3)), np.zeros((1, 1, 3)), np.ones((1, 1), bool))
    frame = history.HistoryFrame(Camera.look_at((0, 0, 3), (0, 0, 0)), np.array([[3.0]]), np.array([[[0.0, 0.0, 1.0]]]),
                                 np.array([[[1.0, 1.0, 1.0]]]), np.array([[8.0]]))
    filtered = np.zeros((1, 1, 3))
    early = history.blend(frame, view, filtered, np.ones((1, 1), bool), 8.0, s, boost=history.filter_boost(1, 4, s))
    done = history.blend(frame, view, filtered, np.ones((1, 1), bool), 8.0, s, boost=history.filter_boost(4, 4, s))
    np.testing.assert_allclose(early[0, 0], 1.0 / (1.0 + 16.0 * s["filter_weight"]))
    np.testing.assert_allclose(done[0, 0], 1.0 / (1.0 + s["filter_weight"]))


def test_the_filter_keeps_its_share_within_the_historys_noise_and_loses_it_beyond():
    """filter_agreement: a pixel whose history (64 paths, one exact hit) is 0.5 beside a filter's
    estimate of 0.52 (within 1 / sqrt(64)) shares it as before; beside 1.0 (the filter blurred the lit
    side of an edge into it) the history holds. Off (0): the share as it is, whatever the two say."""
    s = {**history.settings(), "filter_agreement": 2.0, "spatial_sigma_px": 0}
    view = ViewBuffers(np.zeros((1, 2, 3)), np.array([[[0.0, 0.0, 1.0]] * 2]), np.zeros((1, 2, 3)), np.zeros((1, 2, 3)), np.ones((1, 2), bool))
    frame = history.HistoryFrame(Camera.look_at((0, 0, 3), (0, 0, 0)), np.full((1, 2), 3.0), np.array([[[0.0, 0.0, 1.0]] * 2]),
                                 np.full((1, 2, 3), 0.5), np.full((1, 2), 64.0))
    filtered = np.array([[[0.52] * 3, [1.0] * 3]])
    near, far = history.blend(frame, view, filtered, np.ones((1, 2), bool), 64.0, s)[0]
    share = s["filter_weight"] / (1 + s["filter_weight"])
    assert near[0] == pytest.approx(0.5 + share * 0.02, rel=0.01)
    assert far[0] == pytest.approx(0.5, abs=0.01)
    off = history.blend(frame, view, filtered, np.ones((1, 2), bool), 64.0, {**s, "filter_agreement": 0})[0]
    np.testing.assert_allclose(off[:, 0], 0.5 + share * (filtered[0, :, 0] - 0.5))


def _hits(field: np.ndarray, paths: float, noise: float = 0.0, seed: int = 0) -> history.HistoryFrame:
    """A history of one hit of `paths` per pixel on a plane facing the camera at depth 3, the hits
    the field plus Gaussian noise of `noise` / sqrt(paths), relative."""
    h, w = field.shape[:2]
    rng = np.random.default_rng(seed)
    noisy = field * (1 + noise / np.sqrt(paths) * rng.standard_normal(field.shape[:2]))[..., None]
    return history.HistoryFrame(Camera.look_at((0, 0, 3), (0, 0, 0)), np.full((h, w), 3.0), np.broadcast_to([0.0, 0.0, 1.0], (h, w, 3)).copy(),
                                noisy, np.full((h, w), float(paths)))


def test_the_spatial_filter_cleans_noisy_hits_and_keeps_a_converged_edge():
    """One hit per pixel: noisy (16 paths, per-path noise 1) on a flat field the filter's mean is
    cleaner and counts as more paths; converged (4096 paths) across an edge of 2:1 it keeps the
    edge (the range term), where without the range term it blurs it; another surface's pixels
    (depth 2 % away) never mix in."""
    s = history.settings()
    flat = np.full((32, 32, 3), 0.5)
    noisy = _hits(flat, 16, noise=1.0)
    out = history.spatial(noisy, s)
    assert np.abs(out.irradiance - flat)[4:-4, 4:-4].std() < 0.6 * np.abs(noisy.irradiance - flat)[4:-4, 4:-4].std()
    assert np.median(out.weight) > 3 * 16  # about 5 hits' worth

    edge = np.where(np.arange(32)[None, :, None] < 16, 1.0, 0.5) * np.ones((32, 32, 3))
    sharp = history.spatial(_hits(edge, 4096), s)
    assert np.abs(sharp.irradiance - edge).max() < 0.01
    blurred = history.spatial(_hits(edge, 4096), {**s, "spatial_range": 0})
    assert np.abs(blurred.irradiance - edge)[:, 15:17].min() > 0.05

    apart = _hits(edge, 16)
    apart.depth[:, 16:] = 3.0 * 1.05  # the right half: another surface behind
    out = history.spatial(apart, {**s, "spatial_range": 0})
    np.testing.assert_allclose(out.irradiance, edge, atol=1e-9)
    assert history.spatial(apart, {**s, "spatial_sigma_px": 0}) is apart
