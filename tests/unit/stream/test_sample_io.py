"""A sample's metadata (sample_meta): what cleaned its irradiance, at what cost, and how many paths
per pixel stand behind it (its own and an accumulated history's)."""

from dataclasses import replace

import numpy as np
import pytest

from srssis.camera import Camera
from srssis.render.accumulate import Prior
from srssis.render.sampler import Sample
from srssis.stream.sample_io import encode_frame


def _wall(width=24, height=16, spp=8) -> Sample:
    """A noisy wall of albedo 0.5 that every ray hits, but for a missed top row."""
    rng = np.random.default_rng(1)
    shape = (height, width, 3)
    normal = np.zeros(shape, np.float32)
    normal[1:, :, 2] = 1
    return Sample(camera=Camera.look_at((0, 1, 3), (0, 1, 0)).with_aspect(width / height), width=width, height=height,
                  spp=spp, seed=0, passes=1, radiance=rng.uniform(0.0, 3.0, shape).astype(np.float32),
                  emission=np.zeros(shape, np.float32), albedo=np.full(shape, 0.5, np.float32),
                  depth=np.full((height, width), 3.0, np.float32), normal=normal, position=np.zeros(shape, np.float32),
                  render_ms=12.0, variant="scalar_rgb")


def test_a_plain_sample_is_not_denoised_and_has_its_own_paths_only():
    meta = encode_frame(_wall(spp=8), "cornell").meta
    assert (meta["denoise"], meta["denoise_ms"], meta["history_spp"]) == ("off", 0.0, 8.0)


def test_an_accumulated_sample_counts_its_historys_paths():
    sample = _wall(spp=8)
    length = np.zeros((16, 24), np.float32)
    length[:, :12] = 24  # half the pixels found 24 paths of history
    sample = replace(sample, prior=Prior(np.ones((16, 24, 3), np.float32), length))
    meta = encode_frame(sample, "cornell").meta
    assert meta["history_spp"] == pytest.approx(8 + 12, abs=0.01)  # the mean over valid pixels


def test_a_denoised_sample_names_its_method_and_time():
    pytest.importorskip("pyoidn")
    meta = encode_frame(replace(_wall(), denoiser="oidn"), "cornell").meta
    assert meta["denoise"] == "oidn" and meta["denoise_ms"] > 0
