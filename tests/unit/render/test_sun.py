"""The sun on the client (srssis.render.sun): samples without their first hit's directional light."""

import math

import numpy as np
import pytest

from scene_fixtures import interior, quad
from srssis import SrssisError
from srssis.camera import Camera
from srssis.render import sun
from srssis.render.accumulate import History
from srssis.render.jobs import SampleJob
from srssis.render.sampler import Sampler
from srssis.render.service import LocalRenderer
from srssis.scene import registry
from srssis.scene.builders.gltf_builder import GltfBuilder
from srssis.scene.gltf import load_gltf

SUN = np.array([0.3, -1.0, 0.6]) / np.linalg.norm([0.3, -1.0, 0.6])  # the box's shadow falls toward the camera
LUX = 3.0


def _sunlit(tmp_path, extra_sun=False, sky=False):
    """A grey floor with a box on it, lit by one sun (and a second one, or a sky, if asked)."""
    b = GltfBuilder()
    grey = b.add_material("grey", base_color=(0.5, 0.5, 0.5))
    b.add_mesh("floor", *quad((-3, 0, 3), (6, 0, 0), (0, 0, -6)), material=grey)
    for corner, u, v in [((-0.5, 0, 0.5), (1, 0, 0), (0, 1, 0)), ((0.5, 0, 0.5), (0, 0, -1), (0, 1, 0)),
                         ((0.5, 0, -0.5), (-1, 0, 0), (0, 1, 0)), ((-0.5, 0, -0.5), (0, 0, 1), (0, 1, 0)),
                         ((-0.5, 1, 0.5), (1, 0, 0), (0, 0, -1))]:
        b.add_mesh("box", *quad(corner, u, v), material=grey)
    b.add_directional_light("sun", SUN, (1, 1, 1), LUX)
    if extra_sun:
        b.add_directional_light("moon", (0, -1, 0), (1, 1, 1), 0.1)
    if sky:
        b.set_environment(constant=(0.2, 0.3, 0.4))
    path = tmp_path / "sunlit.glb"
    path.write_bytes(b.to_glb())
    return path


CAMERA = Camera.look_at((0, 5, 3), (0, 0, 0), up=(0, 1, 0), fov=60)


def test_a_sample_without_its_sun_is_the_sample_less_the_exact_direct_sun(tmp_path):
    """One sun and no other light, direct light only (max_depth 2): next-event estimation of a delta
    light is exact, so the sample's irradiance is E cos V / π to float precision, and without the
    sun it is 0; the ray-traced term agrees where no shadow edge crosses the texel."""
    path = _sunlit(tmp_path)
    sampler = Sampler(path)
    full = sampler.render(CAMERA, 80, 60, 4, seed=1, max_depth=2)
    without = sampler.render(CAMERA, 80, 60, 4, seed=1, max_depth=2, sun=sun.CLIENT)
    assert (full.sun, without.sun) == (sun.SAMPLE, sun.CLIENT)
    exact = sun.direct_sun(load_gltf(path), sampler._mi_scene, full.position, full.normal, full.hit)
    valid = full.valid & full.hit
    lit = exact.mean(-1) > 0
    assert 0.5 < lit[valid].mean() < 0.97  # the box shadows part of the floor
    assert np.abs(without.irradiance[valid]).max() < 1e-6
    lit_level = LUX * max(0.0, -SUN[1]) / math.pi  # the floor, facing up
    floor = valid & (np.abs(full.normal[..., 1] - 1) < 1e-4) & interior(lit) & interior(interior(lit))
    assert floor.sum() > 100
    np.testing.assert_allclose(full.irradiance[floor], lit_level, rtol=1e-4)
    np.testing.assert_allclose(exact[floor], lit_level, rtol=1e-5)
    shadow = valid & interior(~lit & valid)
    assert shadow.sum() > 20 and np.abs(full.irradiance[shadow]).max() < 1e-6


def test_in_a_sunlit_courtyard_sample_minus_sunless_sample_is_the_direct_sun_on_average():
    """The atrium (sky, sun, bounces): two independent estimates, whose difference has the mean of
    the ray-traced direct sun, and the sunless sample is smoother (no shadow edge in it)."""
    path = registry.resolve("atrium")
    scene = load_gltf(path)
    sampler = Sampler(path)
    cam = scene.poses["default"]
    full = sampler.render(cam, 32, 32, 128, seed=1)
    without = sampler.render(cam, 32, 32, 128, seed=2, sun=sun.CLIENT)
    exact = sun.direct_sun(scene, sampler._mi_scene, full.position, full.normal, full.hit)
    v = full.valid & without.valid
    assert exact[v].mean() > 0.3 * full.irradiance[v].mean()  # the sun is much of the light here
    np.testing.assert_allclose((full.irradiance - without.irradiance)[v].mean(0), exact[v].mean(0), rtol=0.04)
    step = lambda irr: np.abs(np.diff(irr.mean(-1), axis=1)).mean()  # noqa: E731
    assert step(without.irradiance) < 0.6 * step(full.irradiance)


def test_a_scene_the_client_cannot_draw_the_sun_of_keeps_it_in_its_samples(tmp_path):
    """Two suns (max_lights 1), or none: sun = "client" renders the paper's sample and says so."""
    two = Sampler(_sunlit(tmp_path, extra_sun=True))
    assert two.render(CAMERA, 8, 8, 1, sun=sun.CLIENT).sun == sun.SAMPLE
    none = Sampler(registry.resolve("cornell"))
    cam = load_gltf(registry.resolve("cornell")).poses["default"]
    a, b = (none.render(cam, 8, 8, 4, seed=1, sun=mode) for mode in (sun.SAMPLE, sun.CLIENT))
    assert b.sun == sun.SAMPLE and np.array_equal(a.radiance, b.radiance)  # the very same paths
    assert sun.effective(load_gltf(_sunlit(tmp_path)), sun.CLIENT) == sun.CLIENT


def test_a_job_names_a_known_sun_mode(tmp_path):
    job = SampleJob(str(_sunlit(tmp_path)), CAMERA, 8, 8, 1, sun="moon")
    with pytest.raises(SrssisError, match="sun is one of"):
        job.check()


def test_a_history_of_the_other_sun_mode_is_not_reprojected(tmp_path):
    """A history with the sun in it would put the sun twice into a sunless sample (and the reverse)."""
    path = str(_sunlit(tmp_path, sky=True))
    renderer = LocalRenderer()
    first = renderer.sample(SampleJob(path, CAMERA, 16, 12, 4, seed=1))
    same = renderer.sample(SampleJob(path, CAMERA, 16, 12, 4, seed=2), history=History.of(first))
    other = renderer.sample(SampleJob(path, CAMERA, 16, 12, 4, seed=2, sun=sun.CLIENT), history=History.of(first))
    assert same.prior is not None and same.history_spp > 4
    assert other.prior is None and other.history_spp == pytest.approx(4)


def test_a_sample_asked_for_without_a_sun_it_does_not_have_is_refined_like_any_other():
    """cornell has no sun: sun = "client" gives a "sample" sample, and the next pass of the same job
    refines it (a live session's default is "client")."""
    path = str(registry.resolve("cornell"))
    cam = load_gltf(path).poses["default"]
    renderer = LocalRenderer()
    first = renderer.sample(SampleJob(path, cam, 12, 12, 4, seed=1, sun=sun.CLIENT))
    more = renderer.sample(SampleJob(path, cam, 12, 12, 4, seed=1, sun=sun.CLIENT), previous=first)
    assert first.sun == sun.SAMPLE and more.spp == 8 and more.passes == 2
