"""Bandwidth and server cost along a camera path, on a tiny render of the built-in Cornell box."""

import numpy as np

from srssis.bench.path import path_cameras
from srssis.bench.stream_cost import measure
from srssis.scene.gltf import load_gltf
from srssis.render.sampler import Sampler
from srssis.scene import registry


def test_the_bench_path_is_smooth_and_ends_on_its_keyframes():
    scene = load_gltf(registry.builtin_path("cornell"))
    cams = path_cameras(scene, fps=30)
    keys = scene.camera_paths["bench"]["keyframes"]
    assert len(cams) == 30 * (len(keys) - 1) + 1
    np.testing.assert_allclose(cams[0].matrixWorld, keys[0]["matrixWorld"], atol=1e-9)
    np.testing.assert_allclose(cams[-1].matrixWorld, keys[-1]["matrixWorld"], atol=1e-9)
    steps = [np.linalg.norm(b.position - a.position) for a, b in zip(cams, cams[1:])]
    assert max(steps) < 0.1  # no jumps between display frames


def test_irradiance_streams_are_cheaper_than_native_and_shrink_with_magnification():
    scene = load_gltf(registry.builtin_path("cornell"))
    cams = path_cameras(scene, fps=30)[:12]
    bandwidth, server = measure(Sampler(scene), cams, 96, 96, [2, 4], spp=4)
    bps = {(r["scale"], r["interpolation"]): r["bytes_per_s"] for r in bandwidth}
    assert bps[(2, False)] < bps[(1, False)] and bps[(4, False)] < bps[(2, False)]
    assert bps[(4, True)] < bps[(4, False)]  # interpolation sends a quarter of the frames
    ms = {r["scale"]: r["ms_per_frame"] for r in server}
    assert ms[4] < ms[1]
