"""The client's sample G-buffer against Mitsuba's for the same camera: pixel (i, j) must be the
same ray on both sides (mind the row order)."""

import numpy as np
import pytest

from srssis.bench.client import open_client, read_sample_buffers, sample_message
from srssis.scene.gltf import load_gltf
from srssis.render.sampler import Sampler
from srssis.scene import registry


def _non_silhouette(depth: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Pixels whose 3x3 neighbourhood is all geometry, without a depth jump or a crease (where a
    sub-pixel difference in where the ray lands changes the answer, parity is ill-posed)."""
    h, w = depth.shape
    ok = depth > 0
    pad_d = np.pad(depth, 1, mode="edge")
    pad_n = np.pad(normal, ((1, 1), (1, 1), (0, 0)), mode="edge")
    for dy in range(3):
        for dx in range(3):
            d, n = pad_d[dy : dy + h, dx : dx + w], pad_n[dy : dy + h, dx : dx + w]
            ok &= (d > 0) & (np.abs(d - depth) < 0.05 * depth) & ((n * normal).sum(-1) > np.cos(np.radians(10)))
    return ok


@pytest.mark.parametrize("scene,pose,size", [("room", "corner", (120, 80)), ("billiards", "default", (96, 96)), ("atrium", "tilted", (80, 112))])
def test_client_gbuffer_matches_mitsuba(page, server, scene, pose, size):
    w, h = size
    data = load_gltf(registry.builtin_path(scene))
    sample = Sampler(data).render(data.poses[pose], w, h, spp=1, seed=0)
    open_client(page, server, scene=scene, width=2 * w, height=2 * h)
    page.evaluate("(m) => window.srssis.loadSample(m)", sample_message(sample, scene))
    _, gbuf, _ = read_sample_buffers(page, "newer")
    depth, normal = np.flipud(sample.depth), np.flipud(sample.normal)  # Mitsuba rows run down
    ours = _non_silhouette(depth, normal)
    assert ours.mean() > 0.5
    assert ((gbuf[..., 3] > 0) == (depth > 0)).mean() > 0.99  # same coverage
    rel = np.abs(gbuf[..., 3] - depth) / np.maximum(depth, 1e-6)
    cos = np.clip((gbuf[..., :3] * normal).sum(-1), -1, 1)
    angle = np.degrees(np.arccos(cos))
    assert (rel[ours] < 0.01).mean() >= 0.99, np.percentile(rel[ours], 99)
    assert (angle[ours] < 2.0).mean() >= 0.99, np.percentile(angle[ours], 99)


def test_a_jittered_sample_gbuffer_matches_mitsuba(page, server):
    """Jittered samples at rest: the client rasterizes a jittered sample through its camera's view
    offset, so its texels are the server's shifted rays; the unjittered G-buffer is further off
    than the client is from the server by far (the test would see a jitter left out)."""
    w, h = 96, 72
    data = load_gltf(registry.builtin_path("room"))
    sampler = Sampler(data)
    camera = data.poses["corner"].with_aspect(w / h)
    sample = sampler.render(camera.with_jitter((0.375, -0.25)), w, h, spp=1, seed=0)
    plain = sampler.render(camera, w, h, spp=1, seed=0)
    open_client(page, server, scene="room", width=2 * w, height=2 * h)
    page.evaluate("(m) => window.srssis.loadSample(m)", sample_message(sample, "room"))
    _, gbuf, meta = read_sample_buffers(page, "newer")
    assert meta["camera"]["jitter"] == [0.375, -0.25]
    depth, normal = np.flipud(sample.depth), np.flipud(sample.normal)
    ours = _non_silhouette(depth, normal) & _non_silhouette(np.flipud(plain.depth), np.flipud(plain.normal))
    assert ours.mean() > 0.5
    assert ((gbuf[..., 3] > 0) == (depth > 0)).mean() > 0.99
    client = np.abs(gbuf[..., 3] - depth)[ours].mean()
    unjittered = np.abs(np.flipud(plain.depth) - depth)[ours].mean()
    assert client < 0.1 * unjittered, (client, unjittered)
