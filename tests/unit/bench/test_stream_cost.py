"""Bandwidth and server cost along a camera path, on a tiny render of the built-in Cornell box."""

import numpy as np
import pytest

from srssis.bench.path import path_cameras
from srssis.bench.rows import (IRRADIANCE_ACCUMULATED, IRRADIANCE_DENOISED, IRRADIANCE_STREAM, NATIVE_STREAM,
                               SERVER_ACCUMULATE, SERVER_DENOISE, SERVER_NATIVE, SERVER_NATIVE_DENOISE, SERVER_PROBE_DENOISE,
                               SERVER_PROBE_SAMPLE, SERVER_SAMPLE, BandwidthRow, ServerRow)
from srssis.bench.stream_cost import CLIPPED_BELOW, measure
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
    bps = {(r["scale"], r["interpolation"]): r["bytes_per_s"] for r in bandwidth if r["method"] in (IRRADIANCE_STREAM, NATIVE_STREAM)}
    assert bps[(2, False)] < bps[(1, False)] and bps[(4, False)] < bps[(2, False)]
    assert bps[(4, True)] < bps[(4, False)]  # interpolation sends a quarter of the frames
    ms = {r["scale"]: r["ms_per_frame"] for r in server if r["method"] in (SERVER_SAMPLE, SERVER_NATIVE)}
    assert ms[4] < ms[1]


def test_rows_have_their_types_keys_in_order(measured):
    """What results.json holds: every required key of the row types and, of the others, only
    declared ones, in the order they are declared (the bench adds scene, frames, fps and kbit_per_s)."""
    for rows, kind in zip(measured, (BandwidthRow, ServerRow)):
        for r in rows:
            assert kind.__required_keys__ <= set(r), (kind.__name__, r)
            assert list(r) == [k for k in kind.__annotations__ if k in r], (kind.__name__, r)


def test_every_live_variant_is_streamed_at_constant_quality_and_at_the_cap(measured):
    bandwidth, _ = measured
    by = {(r["method"], r["scale"], r["interpolation"]): r for r in bandwidth}
    for method in (IRRADIANCE_STREAM, IRRADIANCE_DENOISED, IRRADIANCE_ACCUMULATED):
        for scale in (2, 4):
            for interp in (False, True):
                r = by[method, scale, interp]
                assert r["spp"] == 4 and 0 < r["capped_bytes_per_s"] and isinstance(r["clipped"], bool)
                assert r["clipped"] == (r["capped_bytes_per_s"] < CLIPPED_BELOW * r["bytes_per_s"])
    # 4 spp noise is what the encoder spends its bits on: the denoised stream is far cheaper
    assert by[IRRADIANCE_DENOISED, 2, False]["bytes_per_s"] < 0.8 * by[IRRADIANCE_STREAM, 2, False]["bytes_per_s"]


def test_the_denoiser_and_the_accumulation_are_server_rows_of_their_own(measured):
    _, server = measured
    by = {(r["method"], r["scale"]): r for r in server if r["scale"] == r["scale"]}  # the probes' scale is NaN
    for scale in (2, 4):
        sample = by[SERVER_SAMPLE, scale]
        for step in (SERVER_DENOISE, SERVER_ACCUMULATE):
            row = by[step, scale]
            assert row["ms_per_frame"] > 0 and (row["width"], row["height"]) == (sample["width"], sample["height"])
            assert row["ratio_to_sample"] == pytest.approx(row["ms_per_frame"] / sample["ms_per_frame"])
    assert by[SERVER_NATIVE_DENOISE, 1]["ms_per_frame"] > 0
    probes = {r["method"]: r for r in server if r["method"] in (SERVER_PROBE_SAMPLE, SERVER_PROBE_DENOISE)}
    assert all((r["width"], r["height"]) == (150, 150) and r["ms_per_frame"] > 0 for r in probes.values()) and len(probes) == 2
