"""Sample sizes and clip planes quantised where they enter the sampler (a bounded set of JIT
shapes), with the pixel parity kept: pixel (i, j) of a sample is still the ray its camera puts
through it at its size; and the caches behind it bounded."""

import math

import numpy as np
import pytest

from srssis.camera import Camera, project, window_to_image
from srssis.render import sampler as sampler_module
from srssis.render import shapes
from srssis.render.sampler import Sampler
from srssis.render.shapes import KernelBudget, padded_side, sample_camera, shape, snap_far, snap_near
from srssis.scene import registry
from srssis.scene.gltf import load_gltf


def test_sides_snap_up_to_a_small_ladder_centred_and_never_much_larger():
    sides = {n: padded_side(n) for n in range(1, 8193)}
    assert all(m >= n and (m - n) % 2 == 0 for n, m in sides.items())  # centred crop
    assert all(m - n <= 16 for n, m in sides.items() if n <= 256)
    assert all(m <= 1.125 * n + 1 for n, m in sides.items() if n > 256)  # at most 12.5 % more
    assert len(set(sides.values())) <= 120  # against 8192 compiles
    assert [padded_side(n) for n in (16, 17, 20, 96, 144, 256, 257, 300, 512, 4096)] == [16, 33, 32, 96, 144, 256, 289, 320, 512, 4096]


def test_clip_planes_snap_outward_to_powers_of_two_within_the_schema():
    for near in (1e-7, 0.001, 0.05, 0.1, 0.5, 1.0, 3.3, 1000.0):
        snapped = snap_near(near)
        assert snapped <= near or snapped == shapes.MIN_NEAR
        assert math.log2(snapped).is_integer() and snap_near(snapped) == snapped
    for far in (0.2, 10.0, 100.0, 1234.5, 999999.0):
        snapped = snap_far(far)
        assert far <= snapped <= 1e6 and snap_far(snapped) == snapped
    assert len({snap_near(0.01 + 0.001 * i) for i in range(60)}) == 4  # 60 nears from 0.01 to 0.069: one per octave


def test_the_sample_camera_is_the_view_asked_for_with_the_planes_used():
    cam = Camera.look_at((1, 2, 3), (0, 0, 0), fov=50, aspect=1.0, near=0.05, far=100)
    got = sample_camera(cam, 40, 30)
    assert got.matrixWorld == cam.matrixWorld and got.fov == cam.fov and got.aspect == 40 / 30
    assert (got.near, got.far) == (0.03125, 128.0)
    assert sample_camera(got, 40, 30) == got  # idempotent: a refinement renders the same shape
    Camera.model_validate(got.model_dump())  # still a valid camera state for the client


@pytest.mark.parametrize("width,height", [(37, 21), (50, 30), (300, 173), (16, 16)])
def test_the_padded_film_keeps_the_pixel_pitch(width, height):
    cam = Camera.look_at((0, 1, 3), (0, 1, 0), fov=60)
    view = shape(cam, width, height)
    assert view.render_width >= width and view.render_height >= height
    assert (view.render_width - width) % 2 == 0 == (view.render_height - height) % 2
    pitch = lambda fov, h: math.tan(math.radians(fov) / 2) / h
    assert pitch(view.render_camera.fov, view.render_height) == pytest.approx(pitch(cam.fov, height), rel=1e-12)
    assert view.render_camera.aspect == view.render_width / view.render_height
    image = np.arange(view.render_height * view.render_width).reshape(view.render_height, view.render_width)
    assert view.crop(image).shape == (height, width) and view.crop(image)[0, 0] == view.y0 * view.render_width + view.x0


@pytest.fixture(scope="module")
def room():
    scene = load_gltf(registry.builtin_path("room"))
    return scene, Sampler(scene)


@pytest.mark.parametrize("width,height", [(37, 21), (50, 30), (24, 40)])
def test_each_pixel_of_a_padded_sample_is_the_ray_its_camera_puts_through_it(room, width, height):
    """The client's contract: a sample says its size and camera, and the client rasterizes its
    G-buffer from them; so every pixel's centre ray must hit where that camera projects it."""
    scene, sampler = room
    camera = scene.poses["corner"]
    sample = sampler.render(camera, width, height, spp=1)
    assert (sample.width, sample.height) == (width, height) and sample.radiance.shape == (height, width, 3)
    assert sample.camera == sample_camera(camera, width, height)
    assert shape(camera, width, height).padded
    xy = window_to_image(project(sample.camera, sample.position.astype(np.float64), width, height)[..., :2], height)
    x, y = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    assert sample.hit.mean() > 0.9
    err = np.hypot(xy[..., 0] - x, xy[..., 1] - y)[sample.hit]
    assert err.max() < 1e-2, err.max()  # a hundredth of a pixel (float32 positions)
    refined = sampler.refine(sample, 1)  # the same shape again, no new camera
    assert refined.camera == sample.camera and refined.spp == 2


def test_sensors_and_integrators_stay_bounded_after_many_shapes(room):
    _, sampler = room
    camera = Camera.look_at((0, 1, 3), (0, 1, 0))
    for n in range(8, 400, 9):  # dozens of sizes: only loading sensors, nothing rendered
        sampler._sensor(shape(camera, n, n // 2 + 1))
    assert len(sampler._sensors) <= sampler_module.MAX_SENSORS
    assert sum(w * h for w, h in sampler._sensors) <= max(sampler_module.SENSOR_PIXELS, max(w * h for w, h in sampler._sensors))
    for depth in range(1, 65):
        sampler.integrator({"type": "path", "max_depth": depth})
    assert len(sampler._loaded) <= sampler_module.MAX_INTEGRATORS


def test_the_kernel_budget_flushes_once_it_holds_its_limit(monkeypatch):
    budget = KernelBudget(max_keys=4)
    flushed = []
    monkeypatch.setattr(budget, "flush", lambda: (flushed.append(len(budget.keys)), budget.keys.clear()))
    for near in [0.1, 0.2, 0.1, 0.3, 0.4, 0.1, 0.5, 0.6] * 10:
        budget.use(("scene", "radiance", near))
        assert len(budget.keys) <= 4
    assert flushed and all(n == 4 for n in flushed)


def test_a_real_flush_gives_the_memory_back_and_renders_on():
    budget = KernelBudget(max_keys=1)
    budget.use("a")
    budget.use("b")  # flushes every compiled kernel of the process
    assert budget.flushes == 1 and budget.keys == {"b"}
