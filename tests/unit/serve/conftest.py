"""Synthetic sample frames for the session's parts (no Mitsuba render)."""

import numpy as np
import pytest

from srssis.camera import Camera
from srssis.render.sampler import Sample


def synthetic_sample(width: int = 24, height: int = 16, spp: int = 8, camera: Camera | None = None, seed: int = 0) -> Sample:
    """A sample frame of a white-ish wall in front of the camera: noisy radiance, albedo 0.5."""
    rng = np.random.default_rng(seed)
    shape = (height, width, 3)
    camera = (camera or Camera.look_at((0, 1, 3), (0, 1, 0))).with_aspect(width / height)
    normal = np.zeros(shape, np.float32)
    normal[..., 2] = 1
    return Sample(camera=camera, width=width, height=height, spp=spp, seed=seed, passes=1,
                  radiance=rng.uniform(0.0, 3.0, shape).astype(np.float32), emission=np.zeros(shape, np.float32),
                  albedo=np.full(shape, 0.5, np.float32), depth=np.full((height, width), 3.0, np.float32), normal=normal,
                  position=np.zeros(shape, np.float32), render_ms=12.0, variant="scalar_rgb")


@pytest.fixture
def make_sample():
    return synthetic_sample
