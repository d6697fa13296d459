"""Both halves read the same bytes the same way: three.js's GLTFLoader in Chromium against the
server's glTF loader, and three.js's projection against the NumPy one."""

import numpy as np
import pytest

from srssis.camera import Camera, project
from srssis.scene.gltf import load_gltf
from srssis.scene import registry


def _inspect(page, server, scene):
    page.goto(f"{server}/web/inspect.html?scene={scene}&size=128")
    return page.evaluate("async () => { const r = await window.srssisInspect; return {info: r.info, poses: r.poses}; }")


@pytest.mark.parametrize("scene", registry.BUILTIN)
def test_three_reads_what_the_server_reads(page, server, scene):
    ours = load_gltf(registry.builtin_path(scene))
    theirs = _inspect(page, server, scene)
    info = theirs["info"]
    assert info["triangles"] == ours.triangle_count
    for kind in ("point", "spot", "directional"):
        assert info["lights"][kind] == sum(l.kind == kind for l in ours.lights), kind
    assert set(theirs["poses"]) == set(ours.poses)
    for name, state in theirs["poses"].items():
        np.testing.assert_allclose(state["matrixWorld"], ours.poses[name].matrixWorld, atol=1e-5)
        assert state["fov"] == pytest.approx(ours.poses[name].fov, rel=1e-5)


def test_numpy_projection_matches_three(page, server):
    _inspect(page, server, "cornell")
    rng = np.random.default_rng(5)
    points = rng.uniform(-2, 2, (50, 3)) + [0, 1, -1]
    for roll, fov, (w, h) in ((0, 40, (320, 200)), (33, 75, (150, 300)), (-120, 90, (640, 480))):
        cam = Camera.look_at((0.4, 1.1, 3.5), (0, 0.9, 0), fov=fov, aspect=w / h, roll_deg=roll)
        js = page.evaluate("([s, p, w, h]) => window.srssisInspect.then(r => r.projectToWindow(s, p, w, h))",
                           [cam.model_dump(), points.tolist(), w, h])
        np.testing.assert_allclose(np.array(js), project(cam, points, w, h), atol=1e-3)
