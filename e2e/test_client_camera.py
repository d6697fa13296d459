"""The client shows the camera it was given: after a frame (OrbitControls turns the camera to its
target every frame) a pose set with setCamera is still that pose, roll included, and the page
starts at the scene's default pose."""

import numpy as np
import pytest

from srssis.bench.client import open_client
from srssis.camera import Camera
from srssis.scene.gltf import load_gltf
from srssis.scene import registry


def _shown(page) -> Camera:
    page.evaluate("() => window.srssis.renderFrame()")
    return Camera(**page.evaluate("() => window.srssis.getCamera()"))


def test_the_page_starts_at_the_default_pose(page, server):
    open_client(page, server, scene="cornell", width=120, height=90)
    default = load_gltf(registry.builtin_path("cornell")).poses["default"]
    assert np.allclose(_shown(page).matrix, default.matrix, atol=1e-5)


@pytest.mark.parametrize("scene,pose", [("cornell", "tilted"), ("atrium", "default")])
def test_a_pose_survives_the_next_frame(page, server, scene, pose):
    open_client(page, server, scene=scene, width=120, height=90)
    camera = load_gltf(registry.builtin_path(scene)).poses[pose]
    page.evaluate("(c) => window.srssis.setCamera(c)", camera.model_dump())
    for _ in range(3):
        shown = _shown(page)
    assert np.allclose(shown.matrix, camera.matrix, atol=1e-5), (shown.matrix, camera.matrix)
