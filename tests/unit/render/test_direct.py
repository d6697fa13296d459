"""The direct irradiance estimate (srssis.render.direct): a white first bounce instead of eq. 4's ratio."""

import importlib
import math
import time

import numpy as np
import pytest

from scene_fixtures import checker, interior, quad
from srssis import SrssisError
from srssis.camera import Camera
from srssis.scene.gltf import load_gltf
from srssis.scene.materials import srgb_to_linear
from srssis.render.sampler import Sample, Sampler
from srssis.scene import registry
from srssis.scene.builders.gltf_builder import GltfBuilder
from srssis.render import direct
from srssis.render.direct import DirectSample, direct_sample, render_direct, render_direct_irradiance


def _write(tmp_path, b: GltfBuilder, name: str):
    path = tmp_path / f"{name}.glb"
    path.write_bytes(b.to_glb())
    return path


def _ratio(sample: DirectSample) -> Sample:
    """The same buffers seen through eq. 4."""
    return Sample(**{k: getattr(sample, k) for k in Sample.__dataclass_fields__})


@pytest.fixture(scope="module")
def cornell():
    return Sampler(registry.resolve("cornell"))


def test_agrees_with_eq4_on_the_cornell_box(cornell):
    """Both are unbiased estimates of E/π on diffuse surfaces: independent seeds, same mean."""
    cam = load_gltf(registry.resolve("cornell")).poses["default"]
    d = direct_sample(cornell, cam, 32, 32, 256, seed=11)
    r = _ratio(direct_sample(cornell, cam, 32, 32, 256, seed=12))
    assert isinstance(d, DirectSample) and np.array_equal(d.valid, r.valid) and d.valid.mean() > 0.9
    v = d.valid
    np.testing.assert_allclose(d.irradiance[v].mean(0), r.irradiance[v].mean(0), rtol=0.02)
    # per pixel, where the surface is flat around it, the two differ by noise only
    n = d.normal
    flat = v.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            flat &= np.roll(v, shift, axis) & ((np.roll(n, shift, axis) * n).sum(-1) > 0.999)
    a, b = d.irradiance.mean(-1)[flat], r.irradiance.mean(-1)[flat]
    rel = (a - b) / ((a + b) / 2)
    assert flat.sum() > 300
    assert abs(np.median(rel)) < 0.02 and np.median(np.abs(rel)) < 0.1


@pytest.fixture(scope="module")
def furnace(tmp_path_factory):
    """Inside a closed cube whose walls all emit LE and reflect RHO: with max_depth D (path segments)
    the radiance is LE·Σ_{k<D} ρ^k everywhere, so the irradiance is I = LE·Σ_{k<D-1} ρ^k."""
    b = GltfBuilder()
    m = b.add_material("glow", base_color=(0.5,) * 3, emissive=(1.0, 0.5, 0.25))
    faces = [((-1, -1, -1), (0, 0, 2), (2, 0, 0)), ((-1, 1, -1), (2, 0, 0), (0, 0, 2)),
             ((-1, -1, -1), (0, 2, 0), (0, 0, 2)), ((1, -1, -1), (0, 0, 2), (0, 2, 0)),
             ((-1, -1, -1), (2, 0, 0), (0, 2, 0)), ((-1, -1, 1), (0, 2, 0), (2, 0, 0))]
    for i, (corner, u, v) in enumerate(faces):
        assert np.dot(np.cross(u, v), np.add(corner, np.add(u, v) / 2)) < 0  # facing in
        b.add_mesh(f"wall{i}", *quad(corner, u, v), material=m)
    return Sampler(_write(tmp_path_factory.mktemp("furnace"), b, "furnace"))


@pytest.mark.parametrize("max_depth", [1, 2, 3, 8])
def test_furnace_counts_path_lengths_like_the_radiance(furnace, max_depth):
    cam = Camera.look_at((0.2, 0.1, 0.5), (-0.3, -0.4, -1), fov=90)
    s = direct_sample(furnace, cam, 16, 16, 64, seed=1, max_depth=max_depth)
    expected = np.array([1.0, 0.5, 0.25]) * sum(0.5**k for k in range(max_depth - 1))
    assert s.valid.all() and s.max_depth == max_depth
    np.testing.assert_allclose(s.irradiance.reshape(-1, 3).mean(0), expected, rtol=0.01, atol=1e-7)
    # NEE + cosine sampling under MIS: every pixel within a few % of it at 64 spp
    if max_depth > 1:
        assert np.abs(s.irradiance / expected - 1).max() < 0.15


@pytest.fixture(scope="module")
def bulb(tmp_path_factory):
    b = GltfBuilder()
    floor = b.add_material("floor", base_color=(1, 1, 1), base_color_texture=b.add_texture(checker(n=8, px=16), "checker"))
    b.add_mesh("floor", *quad((-2, 0, 2), (4, 0, 0), (0, 0, -4)), material=floor)
    b.add_point_light("bulb", (0.3, 1.0, 0.2), (1, 1, 1), 4.0)
    return Sampler(_write(tmp_path_factory.mktemp("bulb"), b, "bulb"))


def test_point_light_is_reached_by_next_event_estimation(bulb):
    """A point light cannot be hit by a sampled ray: all its light comes from NEE, I = I_v cosθ/(π d²)."""
    cam = Camera.look_at((0, 2.2, 2.6), (0, 0.2, -0.6), fov=55)
    s = direct_sample(bulb, cam, 48, 48, 16, seed=3)
    floor = interior(s.hit & (np.abs(s.position[..., 1]) < 1e-3))
    dist = np.linalg.norm(s.position - [0.3, 1.0, 0.2], axis=-1)
    expected = 4.0 * (1.0 / dist) / (math.pi * dist**2)
    ratio = s.irradiance.mean(-1)[floor] / expected[floor]
    assert floor.sum() > 600
    assert np.median(ratio) == pytest.approx(1.0, abs=0.01)
    assert np.quantile(np.abs(ratio - 1), 0.95) < 0.05  # the sub-pixel jitter only: no noise
    # silhouette pixels against the void are the mean over their rays that hit, not dimmed by coverage
    dist_all = np.linalg.norm(s.position - [0.3, 1.0, 0.2], axis=-1)
    rim = s.valid & s.hit & (s.coverage > 0.1) & (s.coverage < 0.9)
    assert rim.sum() > 5
    rim_ratio = s.irradiance.mean(-1)[rim] / (4.0 / (math.pi * dist_all[rim] ** 3))
    assert np.median(rim_ratio) == pytest.approx(1.0, abs=0.05)
    # misses: 0 and invalid, the mean over all rays included; no NaN or inf anywhere
    plain = render_direct_irradiance(bulb, cam, 48, 48, 16, seed=3)
    empty = s.coverage == 0
    assert empty.sum() > 200 and not s.valid[empty].any()
    assert (plain[empty] == 0).all() and (s.irradiance[~s.valid] == 0).all()
    for a in (plain, s.irradiance, s.direct):
        assert a.dtype == np.float32 and a.shape == (48, 48, 3) and np.isfinite(a).all() and (a >= 0).all()


def test_room_is_lit_by_its_point_and_spot_lights():
    scene = load_gltf(registry.builtin_path("room"))
    s = direct_sample(Sampler(scene), scene.poses["default"], 32, 32, 32, seed=2)
    r = _ratio(s)
    assert s.valid.all() and np.isfinite(s.irradiance).all()
    assert (s.irradiance.sum(-1) > 0).mean() > 0.95
    assert s.irradiance.mean() == pytest.approx(r.irradiance.mean(), rel=0.1)


def test_spot_and_directional_lights(tmp_path):
    b = GltfBuilder()
    grey = b.add_material("grey", base_color=(0.5, 0.5, 0.5))
    b.add_mesh("floor", *quad((-3, 0, 3), (6, 0, 0), (0, 0, -6)), material=grey)
    b.add_spot_light("spot", (1.5, 2.0, 0), (0, -1, 0), (1, 1, 1), 20.0, 0.15, 0.25)
    b.add_directional_light("sun", np.array([0.0, -1.0, -1.0]) / math.sqrt(2), (1, 1, 1), 2.0)
    cam = Camera.look_at((0, 6, 0.01), (0, 0, 0), up=(0, 0, -1), fov=60)
    s = direct_sample(Sampler(_write(tmp_path, b, "lights")), cam, 32, 32, 256, seed=1)
    irr = s.irradiance.mean(-1)

    def at(x, z):
        d = np.linalg.norm(s.position[..., [0, 2]] - [x, z], axis=-1)
        return float(np.mean(irr[(d < 0.2) & s.hit]))

    sun_only = 2.0 * math.cos(math.radians(45)) / math.pi
    assert at(-1.5, 0) == pytest.approx(sun_only, rel=0.05)
    assert at(1.5, 0) == pytest.approx(sun_only + 20.0 / (math.pi * 4.0), rel=0.05)


@pytest.mark.parametrize("kind", ["constant", "image"])
def test_environment_is_sampled_and_hit(tmp_path, kind):
    """An open floor under a uniform sky receives E = π·L: I = L, by NEE and by missed cosine rays."""
    b = GltfBuilder()
    b.add_mesh("floor", *quad((-50, 0, 50), (100, 0, 0), (0, 0, -100)), material=b.add_material("w", base_color=(0.6,) * 3))
    if kind == "constant":
        b.set_environment(constant=(0.25, 0.5, 1.0), strength=2.0)
        sky = np.array([0.5, 1.0, 2.0])
    else:
        b.set_environment(image=b.add_texture(np.full((16, 32, 3), 188, np.uint8), "sky"), strength=1.0)
        sky = np.full(3, float(srgb_to_linear(np.array(188 / 255))))
    cam = Camera.look_at((0, 1.5, 0), (0, 1.6, -4), fov=70)
    s = direct_sample(Sampler(_write(tmp_path, b, kind)), cam, 32, 32, 64, seed=2)
    near = s.hit & (np.linalg.norm(s.position - [0, 0, -1.5], axis=-1) < 1.2)
    assert near.sum() > 20
    np.testing.assert_allclose(s.irradiance[near].mean(0), sky, rtol=0.03)
    assert not s.valid[~s.hit & (s.coverage == 0)].any() and (s.irradiance[~s.valid] == 0).all()


def test_the_white_lambertian_faces_the_camera(tmp_path):
    """A one-sided quad seen from behind: Mitsuba's diffuse BSDF reflects nothing there, so eq. 4
    gives 0; the direct estimate flips to the camera's side, as the G-buffer's normals do."""
    b = GltfBuilder()
    b.add_mesh("card", *quad((-1, 0, 1), (0, 0, -2), (2, 0, 0)), material=b.add_material("c", base_color=(0.5,) * 3))  # faces -y
    b.add_point_light("bulb", (0, 1, 0), (1, 1, 1), 2.0)
    cam = Camera.look_at((0, 2, 0.01), (0, 0, 0), up=(0, 0, -1), fov=40)
    s = direct_sample(Sampler(_write(tmp_path, b, "card")), cam, 16, 16, 64, seed=0)
    assert s.hit.all() and (s.normal[..., 1] > 0.99).all()  # the G-buffer's normal faces the camera
    dist = np.linalg.norm(s.position - [0, 1, 0], axis=-1)
    np.testing.assert_allclose(s.irradiance.mean(-1), 2.0 / (math.pi * dist**3), rtol=0.03)  # jitter across a pixel
    assert _ratio(s).irradiance.max() == 0


def _fold(tmp_path, floor_albedo, wall_albedo):
    """A floor meeting a wall, lit by a sun that strikes the wall twice as steeply as the floor."""
    b = GltfBuilder()
    b.add_mesh("floor", *quad((-1, 0, 0), (2, 0, 0), (0, 0, -1)), material=b.add_material("f", base_color=(floor_albedo,) * 3))
    b.add_mesh("wall", *quad((-1, 0, -1), (2, 0, 0), (0, 1, 0)), material=b.add_material("w", base_color=(wall_albedo,) * 3))
    b.add_directional_light("sun", np.array([0.0, -1.0, -2.0]) / math.sqrt(5), (1, 1, 1), math.pi)
    return Sampler(_write(tmp_path, b, f"fold{floor_albedo}-{wall_albedo}"), texel_centre=False)  # eq. 4 over jittered paths


def test_no_albedo_weighting_where_a_pixel_spans_two_materials(tmp_path):
    """With direct light only (max_depth 2) the direct estimate does not depend on any albedo, bit
    for bit; eq. 4 at the fold weights each side's irradiance by its albedo, so the bright floor's
    I = 1/√5 takes over the dark wall's pixels (I = 2/√5) along the edge."""
    cam = Camera.look_at((0, 0.9, 1.2), (0, 0.3, -1), fov=50)
    grey = direct_sample(_fold(tmp_path, 0.5, 0.5), cam, 32, 32, 16, seed=4, max_depth=2)
    contrast = direct_sample(_fold(tmp_path, 0.9, 0.02), cam, 32, 32, 16, seed=4, max_depth=2)
    np.testing.assert_array_equal(grey.direct, contrast.direct)
    np.testing.assert_array_equal(grey.irradiance, contrast.irradiance)
    wall = grey.hit & (np.abs(grey.position[..., 2] + 1) < 1e-3)
    floor = grey.hit & (np.abs(grey.position[..., 1]) < 1e-3)
    for side, value in ((interior(wall), 2 / math.sqrt(5)), (interior(floor), 1 / math.sqrt(5))):
        assert side.sum() > 50
        np.testing.assert_allclose(contrast.irradiance[side], value, rtol=1e-3)
        np.testing.assert_allclose(_ratio(contrast).irradiance[side], value, rtol=1e-3)
    # along the fold: equal albedos make eq. 4 a coverage mean too; unequal ones drag it to the floor
    edge = (wall | floor) & ~interior(wall) & ~interior(floor) & (grey.coverage == 1)
    edge &= (grey.irradiance.mean(-1) > 1.05 / math.sqrt(5)) & (grey.irradiance.mean(-1) < 1.95 / math.sqrt(5))
    assert edge.sum() >= 10
    np.testing.assert_allclose(_ratio(grey).irradiance[edge], grey.irradiance[edge], rtol=1e-4)
    dragged = grey.irradiance.mean(-1)[edge] - _ratio(contrast).irradiance.mean(-1)[edge]
    assert (dragged > 0).all() and dragged.mean() > 0.05


def test_render_ms_counts_the_direct_render_and_integrators_are_cached(cornell):
    cam = load_gltf(registry.resolve("cornell")).poses["default"]
    t0 = time.perf_counter()
    s = direct_sample(cornell, cam, 24, 16, 8, seed=0, max_depth=5)
    wall = 1000 * (time.perf_counter() - t0)
    base = cornell.render(cam, 24, 16, 8, seed=0, max_depth=5)
    assert s.render_ms <= wall and s.render_ms > 0.8 * wall
    np.testing.assert_array_equal(s.radiance, base.radiance)  # the rest of the sample is Sampler.render's
    assert (s.width, s.height, s.irradiance.shape) == (24, 16, (16, 24, 3))
    cached = cornell.integrator(direct.integrator_spec(5))
    render_direct(cornell, cam, 24, 16, 1, max_depth=5)
    assert cornell.integrator(direct.integrator_spec(5)) is cached
    with pytest.raises(SrssisError):
        render_direct_irradiance(cornell, cam, 24, 16, 1, max_depth=0)


def test_registration_is_idempotent(cornell):
    direct.register()
    direct.register()
    again = importlib.reload(direct)  # a second copy of the module registers again without failing
    again.register()
    cam = load_gltf(registry.resolve("cornell")).poses["default"]
    a = again.render_direct_irradiance(cornell, cam, 8, 8, 4, seed=1)
    b = render_direct_irradiance(cornell, cam, 8, 8, 4, seed=1)
    np.testing.assert_array_equal(a, b)
