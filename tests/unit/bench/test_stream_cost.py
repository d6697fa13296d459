"""Bandwidth and server cost along a camera path, on a tiny render of the built-in Cornell box."""

import numpy as np
import pytest

from srssis.bench.path import path_cameras
from srssis.bench.rows import BandwidthRow, ServerRow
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


@pytest.fixture(scope="module")
def measured():
    scene = load_gltf(registry.builtin_path("cornell"))
    cams = path_cameras(scene, fps=30)[:12]
    return measure(Sampler(scene), cams, 96, 96, [2, 4], spp=4)


def test_irradiance_streams_are_cheaper_than_native_and_shrink_with_magnification(measured):
    bandwidth, server = measured
    bps = {(r["scale"], r["interpolation"]): r["bytes_per_s"] for r in bandwidth}
    assert bps[(2, False)] < bps[(1, False)] and bps[(4, False)] < bps[(2, False)]
    assert bps[(4, True)] < bps[(4, False)]  # interpolation sends a quarter of the frames
    ms = {r["scale"]: r["ms_per_frame"] for r in server}
    assert ms[4] < ms[1]


def test_rows_have_their_types_keys_in_order(measured):
    """What results.json holds: the row types' keys, in the order they are declared (the bench adds
    scene, frames, fps and kbit_per_s)."""
    for rows, kind in zip(measured, (BandwidthRow, ServerRow)):
        declared = [k for k in kind.__annotations__ if k in kind.__required_keys__]
        assert all(list(r) == declared for r in rows), kind.__name__
