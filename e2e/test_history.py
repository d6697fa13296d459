"""The display-resolution irradiance history (web/passes/HistoryPass.js) against its NumPy twin
(srssis.twin.history), and what it is for: jittered samples at rest converge to the
full-resolution irradiance of the display pixels' own points."""

import base64
import time
from dataclasses import replace

import numpy as np
import pytest

from srssis.bench.client import open_client, read_buffer, read_sample_buffers, sample_message, wait_for_quiet
from srssis.camera import Camera
from srssis.render import jitter
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.gltf import load_gltf
from srssis.serve.session.scheduler import SHOWN_WAIT_S
from srssis.twin import history as twin
from srssis.twin.superres import NONE, Params, SampleFrame, ViewBuffers, blend_samples, filter_sample, oct_decode

W, H, SCALE = 128, 96, 2
SCENE = "room"


def _moved(cam: Camera, dx, yaw_deg) -> Camera:
    m = cam.matrix.copy()
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    m[:3, :3] = m[:3, :3] @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    m[:3, 3] += m[:3, 0] * dx
    return cam.model_copy(update={"matrixWorld": m.T.ravel().tolist()})


def _view(page) -> ViewBuffers:
    position, normal = (read_buffer(page, n) for n in ("position", "normal"))
    zeros = np.zeros_like(position[..., :3])
    return ViewBuffers(position[..., :3], normal[..., :3], zeros, zeros, position[..., 3] > 0.5)


def _frame(page, which) -> SampleFrame:
    irr, gbuf, meta = read_sample_buffers(page, which)
    return SampleFrame(camera=Camera(**meta["camera"]), irradiance=irr[..., :3].astype(np.float64), gbuffer=gbuf,
                       mean_irradiance=np.asarray(meta.get("mean_irradiance", [0, 0, 0])))


def _client_history(page, filtered: bool = False) -> twin.HistoryFrame:
    """The client's history texels: the raw one, or (`filtered`) as the SR pass reads it."""
    r = page.evaluate("(f) => window.srssis.readHistory(f)", filtered)
    assert r["on"]
    words = np.frombuffer(base64.b64decode(r["data"]), np.uint32).reshape(r["height"], r["width"], 4)
    depth = words[..., 0].view(np.float32).astype(np.float64)
    unorm = np.stack([words[..., 1] & 0xFFFF, words[..., 1] >> 16], -1) / 65535.0
    normal = oct_decode(unorm * 2 - 1)
    half = lambda w: np.stack([(w & 0xFFFF).astype(np.uint16).view(np.float16), (w >> 16).astype(np.uint16).view(np.float16)], -1).astype(np.float64)  # noqa: E731
    rg, bw = half(words[..., 2]), half(words[..., 3])
    return twin.HistoryFrame(None, depth, normal, np.concatenate([rg, bw[..., :1]], -1), bw[..., 1])


def _draw_at(page, camera: Camera, message: dict) -> ViewBuffers:
    page.evaluate("(c) => window.srssis.setCamera(c)", camera.model_dump())
    page.evaluate("(m) => window.srssis.loadSample(m)", message)
    page.evaluate("() => window.srssis.renderFrame()")
    return _view(page)


@pytest.fixture(scope="module")
def scene():
    return load_gltf(registry.builtin_path(SCENE))


def test_history_update_and_blend_match_the_twin(page, server, scene):
    """Two real samples from two cameras, each taken in at its own display camera; then the
    history's texels and the frame's irradiance against the twin's, from the client's own inputs;
    then a third, another jitter grid of the second's resting view (the incomplete cycle's boost)."""
    start = scene.poses["default"].with_aspect(W / H)
    sampler = Sampler(scene)
    # more paths than the newer: its hits, halved by the move (motion_decay), stand out of the tolerances
    older = sampler.render(_moved(start, -0.2, 3).with_aspect(W / H), W // SCALE, H // SCALE, spp=64, seed=1)
    newer = sampler.render(start.with_jitter((0.25, -0.25)), W // SCALE, H // SCALE, spp=16, seed=2)
    first, second = _moved(start, -0.1, 2), start  # the second: where the jittered sample lands exactly
    open_client(page, server, scene=SCENE, width=W, height=H, msaa=0, scale=SCALE)
    view_a = _draw_at(page, first, sample_message(older, SCENE))
    frame_a = _frame(page, "newer")
    view_b = _draw_at(page, second, sample_message(newer, SCENE))
    frame_b = _frame(page, "newer")
    s = twin.settings()
    h1 = twin.update(None, view_a, first, frame_a, SCALE, older.spp, s)
    h2 = twin.update(h1, view_b, second, frame_b, SCALE, newer.spp, s, moved=True)
    ours = _client_history(page)
    covered = view_b.covered
    assert covered.mean() > 0.95
    np.testing.assert_allclose(ours.depth[covered], h2.depth[covered], rtol=1e-4)
    weight_close = np.abs(ours.weight - h2.weight) <= 0.02 * newer.spp + 0.01 * h2.weight
    assert weight_close[covered].mean() > 0.995, np.abs(ours.weight - h2.weight)[covered].max()
    kept = covered & (h2.weight > 0.01 * newer.spp) & weight_close
    assert (h2.weight[covered] > 0.9 * newer.spp).mean() > 0.2  # the jittered sample lands on a quarter of the pixels
    assert ((h1.weight > 0.5 * older.spp) & covered).mean() > 0.0  # and the first sample's hits were carried over
    undecayed = twin.update(h1, view_b, second, frame_b, SCALE, newer.spp, s).weight
    apart = np.abs(undecayed - h2.weight) > 0.02 * newer.spp + 0.01 * h2.weight
    assert apart[covered].mean() > 0.005, "too few hits carried over to see whether the shader decays them"
    rel = np.abs(ours.irradiance - h2.irradiance).max(-1) / np.maximum(h2.irradiance.max(-1), 1e-3)
    assert (rel[kept] < 5e-3).mean() > 0.995, np.percentile(rel[kept], 99.9)

    # the spatial filter (HistoryFilterPass) of the client's own raw texels against the twin's
    seen, expected_seen = _client_history(page, filtered=True), twin.spatial(ours, s)
    has = covered & (expected_seen.weight > 0.01 * newer.spp)
    assert has.mean() > 0.5
    np.testing.assert_allclose(seen.weight[has], expected_seen.weight[has], rtol=2e-3)
    rel = np.abs(seen.irradiance - expected_seen.irradiance).max(-1) / np.maximum(expected_seen.irradiance.max(-1), 1e-3)
    assert (rel[has] < 2e-3).mean() > 0.995, np.percentile(rel[has], 99.9)
    changed = np.abs(expected_seen.irradiance - ours.irradiance).max(-1) / np.maximum(ours.irradiance.max(-1), 1e-3)
    assert (changed[has] > 0.01).mean() > 0.2  # it did filter

    # the frame: the filter's estimate (the paper's two samples) mixed with the history
    params = Params.from_dict(page.evaluate("() => window.srssis.setOptions({})"))
    _, irr, c_new = blend_samples(view_b, frame_a, frame_b, SCALE, params, alpha=1.0)
    _, c_old = filter_sample(view_b, frame_a, SCALE, params)
    assert twin.filter_boost(1, SCALE * SCALE, s, moved=True) == 1.0  # a moved view's jitter is no cycle: no boost
    expected = twin.blend(h2, view_b, irr, (c_new != NONE) | (c_old != NONE), newer.spp, s)
    shader = read_buffer(page, "irradiance")[..., :3]
    rel = np.abs(shader - expected).max(-1) / np.maximum(expected.max(-1), 1e-3)
    assert (rel[covered] < 1e-2).mean() > 0.995, np.percentile(rel[covered], 99.9)
    moved = np.abs(expected - irr).max(-1) / np.maximum(irr.max(-1), 1e-3)
    print(f"history moved the frame > 1 % on {(moved[covered] > 0.01).mean():.3f} of the pixels")
    assert (moved[covered] > 0.01).mean() > 0.05  # the history changed the frame where it had hits, a little

    # a second grid of the resting view: 2 of its cycle's 4 so far, and the filter counts for more
    resting = sampler.render(start.with_jitter((-0.25, 0.25)), W // SCALE, H // SCALE, spp=16, seed=3)
    view_c = _draw_at(page, second, sample_message(resting, SCENE))
    frame_c = _frame(page, "newer")
    h3 = twin.update(h2, view_c, second, frame_c, SCALE, resting.spp, s)
    _, irr, c_new = blend_samples(view_c, frame_b, frame_c, SCALE, params, alpha=1.0)
    _, c_old = filter_sample(view_c, frame_b, SCALE, params)
    supported = (c_new != NONE) | (c_old != NONE)
    expected = twin.blend(h3, view_c, irr, supported, resting.spp, s, twin.filter_boost(2, SCALE * SCALE, s))
    shader = read_buffer(page, "irradiance")[..., :3]
    rel = np.abs(shader - expected).max(-1) / np.maximum(expected.max(-1), 1e-3)
    assert (rel[covered] < 1e-2).mean() > 0.995, np.percentile(rel[covered], 99.9)
    unboosted = twin.blend(h3, view_c, irr, supported, resting.spp, s)
    apart = np.abs(shader - unboosted).max(-1) / np.maximum(unboosted.max(-1), 1e-3)
    print(f"the shader is > 2 % from the unboosted twin on {(apart[covered] > 0.02).mean():.3f} of the pixels")
    assert (apart[covered] > 0.02).mean() > 0.05  # the shader counts the incomplete cycle (without, another frame)


def _stripes(position: np.ndarray) -> np.ndarray:
    """A synthetic irradiance field with sharp edges everywhere: diagonal stripes in world space,
    a few display pixels wide in the default view, and a colour per channel."""
    phase = np.sin(2 * np.pi * (position[..., 0] + 0.7 * position[..., 1] + position[..., 2]) / 0.2)
    base = np.where(phase > 0, 1.6, 0.3)
    return np.stack([base, 0.5 + 0.3 * base, 1.9 - base], -1).astype(np.float32)


def _synthetic(sample, gain: float = 1.0):
    """The sample with its irradiance replaced by the field (times gain) at its texels' points (eq. 4 backwards)."""
    irradiance = gain * _stripes(sample.position.astype(np.float64))
    radiance = sample.emission + sample.albedo * irradiance
    return replace(sample, radiance=radiance.astype(np.float32))


def test_jittered_samples_at_rest_converge_to_the_full_resolution_field(page, server, scene):
    """k² jittered samples of a field with edges everywhere, at one resting camera: the history's
    frame is that field at the display pixels' own points, where one sample (or the same k²
    samples without the history) is the filter's blur of it."""
    camera = scene.poses["default"].with_aspect(W / H)
    sampler = Sampler(scene)
    w, h = W // SCALE, H // SCALE
    # noise-free: each says it has the paths of a converged sample (the history's spatial filter
    # then keeps its edges, as it blurs those of noisy hits)
    samples = [replace(_synthetic(sampler.render(camera.with_jitter(j), w, h, spp=1, seed=0)), spp=1024) for j in jitter.sequence(SCALE)]
    assert np.abs(samples[0].irradiance - _stripes(samples[0].position.astype(np.float64)))[samples[0].valid].max() < 1e-3

    def error_after(messages, history: bool) -> float:
        open_client(page, server, scene=SCENE, width=W, height=H, msaa=0, scale=SCALE, history=int(history))
        for m in messages:
            _draw_at(page, camera, m)
        view = _view(page)
        truth = _stripes(view.position.astype(np.float64))
        shader = read_buffer(page, "irradiance")[..., :3]
        return float(np.abs(shader - truth).mean(-1)[view.covered].mean())

    messages = [sample_message(s, SCENE) for s in samples]
    one = error_after(messages[:1], history=True)
    without = error_after(messages, history=False)
    converged = error_after(messages, history=True)
    print(f"mean |error|: one sample {one:.4f}, {len(messages)} without history {without:.4f}, with history {converged:.4f}")
    assert converged < 0.6 * without
    assert converged < 0.6 * one


def test_a_refinement_replaces_the_sample_it_refines(page, server, scene):
    """The server refines a resting view in steps, each sample holding the paths of the one before:
    the history takes it in over what it had before that one, so it shows the refinement alone."""
    camera = scene.poses["default"].with_aspect(W / H)
    sample = Sampler(scene).render(camera.with_jitter((0.25, 0.25)), W // SCALE, H // SCALE, spp=1, seed=0)  # hits: a grid on pixels
    first, refined = _synthetic(sample), replace(_synthetic(sample, 1.25), spp=4, passes=2)
    open_client(page, server, scene=SCENE, width=W, height=H, msaa=0, scale=SCALE)
    for s in (first, refined):
        _draw_at(page, _moved(camera, 0.0, 0.0), sample_message(s, SCENE))
    ours = _client_history(page)
    view = _view(page)
    alone = twin.update(None, view, camera, _frame(page, "newer"), SCALE, refined.spp)
    both = twin.update(twin.update(None, view, camera, _frame(page, "older"), SCALE, first.spp), view, camera,
                       _frame(page, "newer"), SCALE, refined.spp)
    hits = view.covered & (alone.weight > 0.01 * refined.spp)
    assert hits.mean() > 0.15
    np.testing.assert_allclose(ours.weight[hits], alone.weight[hits], rtol=0.01, atol=0.01)
    assert (both.weight[hits] > 1.2 * alone.weight[hits]).all()  # what taking both in would have held
    truth = 1.25 * _stripes(view.position.astype(np.float64))
    assert np.median(np.abs(ours.irradiance - alone.irradiance).max(-1)[hits]) < 0.01
    assert np.median(np.abs(both.irradiance - truth).max(-1)[hits]) > np.median(np.abs(ours.irradiance - truth).max(-1)[hits])


def test_a_live_resting_view_gets_every_jitter_grid_into_the_history(page, server):
    """The page's video skips frames it cannot keep up with (here: a main thread kept busy while
    the cycle streams); the server sends again every grid's frame that no `shown` message answered
    (scheduler.py), so at rest every display pixel has its own grid's exact hit. Without the
    resends about half the pixels of this view had none: a dotted pattern that never went."""
    max_spp = 8
    open_client(page, server, scene="cornell", width=96, height=72, scale=4, maxspp=max_spp)
    page.evaluate("() => window.srssis.connect()")
    deadline = time.monotonic() + 120
    while page.evaluate("() => window.srssis.stats.samplesReceived") < 1:
        assert time.monotonic() < deadline, "no first frame"
        time.sleep(0.2)
    for _ in range(4):  # each call holds the main thread 1.2 s: frames arriving meanwhile are skipped
        page.evaluate("() => { const t = performance.now(); while (performance.now() - t < 1200); }")
    wait_for_quiet(page, 2 * SHOWN_WAIT_S + 2, timeout=deadline - time.monotonic())  # every grid shown, or given up on
    stats = page.evaluate("() => window.srssis.stats")
    history = _client_history(page)
    page.evaluate("() => window.srssis.disconnect()")
    assert stats["framesSkipped"] > 0, stats  # the video did skip some
    geometry = history.depth > 0
    exact = history.weight >= 0.5 * max_spp  # one exact hit of its own grid, not a corner of the unjittered first sample
    covered = exact[geometry].mean()
    print(f"skipped {stats['framesSkipped']} of {stats['framesReceived'] + stats['framesSkipped']} frames, "
          f"{stats['samplesReceived']} samples taken in; "
          f"{covered:.3f} of the pixels hold their own grid's hit")
    assert covered > 0.97


def test_the_history_decays_once_the_camera_moved_not_at_a_jitter_grid(page, server):
    """HistoryPass's own decision (cameraMoved), on sample metadata: a resting view's jittered grids
    are one view (its history keeps every hit), a moved camera, another size or FOV is not (its
    weight decays, history.motion_decay)."""
    open_client(page, server, scene="cornell", width=64, height=48, scale=2)
    camera = Camera.look_at((0, 1, 3.7), (0, 1, 0), fov=40).model_dump()
    shifted = Camera.look_at((0.01, 1, 3.7), (0.01, 1, 0), fov=40).model_dump()
    meta = lambda cam, jit=None, w=32: {"camera": {**cam, **({"jitter": jit} if jit else {})}, "width": w, "height": 24}
    cases = [(meta(camera, [0.25, -0.25]), None), (meta(camera, [0.25, -0.25]), meta(camera)),
             (meta(camera, [-0.25, 0.25]), meta(camera, [0.25, -0.25])), (meta(shifted), meta(camera)),
             (meta(camera, w=16), meta(camera)), (meta({**camera, "fov": 41}), meta(camera))]
    moved = page.evaluate("""async (cases) => { const { cameraMoved } = await import('/web/passes/HistoryPass.js');
      return cases.map(([m, last]) => cameraMoved(m, last)); }""", cases)
    assert moved == [False, False, False, True, True, True]


def test_the_pages_decay_hit_radius_and_boost_are_the_twins(page, server):
    """HistoryPass's per-sample settings at every magnification, at rest and moved, against the
    twin's (the shader tests above run at one magnification)."""
    open_client(page, server, scene="cornell", width=64, height=48, scale=2)
    s = twin.settings()
    cases = [(k, moved, grids) for k in (1, 1.5, 2, 3, 4, 6) for moved in (False, True) for grids in (0, 1, 3)]
    ours = page.evaluate("""async ([cases, s]) => { const h = await import('/web/passes/HistoryPass.js');
      return cases.map(([k, moved, grids]) => [h.priorDecay(k, moved, s), h.hitRadius(k, moved, s),
        h.filterBoost(grids, Math.max(1, Math.round(k)) ** 2, s.incomplete_cycle_power, moved)]); }""", [cases, s])
    expected = [[twin.prior_decay(k, moved, s), twin.hit_radius(k, moved, s),
                 twin.filter_boost(grids, jitter.cells(k) ** 2, s, moved)] for k, moved, grids in cases]
    np.testing.assert_allclose(ours, expected, rtol=1e-12)
    assert len({round(d, 6) for d, _, _ in expected}) > 2  # the decay does depend on the magnification
