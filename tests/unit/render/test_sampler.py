"""The sampler on a small GLB written here: a textured floor, an emissive quad, a point light."""

import math

import numpy as np
import pytest

from scene_fixtures import CHECKER_SRGB, checker, interior, quad
from srssis.camera import Camera
from srssis.scene.gltf import load_gltf
from srssis.scene.materials import srgb_to_linear
from srssis.render.estimate import estimate_irradiance
from srssis.render.sampler import Sampler
from srssis.scene.builders.gltf_builder import GltfBuilder
from srssis.render.variant import select_variant

LIGHT = np.array([0.3, 1.0, 0.2])
CANDELA = 4.0
EMIT = np.array([3.0, 1.5, 0.5])
W, H = 96, 72


@pytest.fixture(scope="module")
def sampler(tmp_path_factory):
    b = GltfBuilder()
    tex = b.add_texture(checker(n=8, px=16), "checker")
    floor = b.add_material("floor", base_color=(1, 1, 1), base_color_texture=tex)
    glow = b.add_material("glow", base_color=(0, 0, 0), emissive=EMIT)
    b.add_mesh("floor", *quad((-2, 0, 2), (4, 0, 0), (0, 0, -4)), material=floor)
    # a small panel at the back, facing the camera (+Z), too dim to light the floor much
    b.add_mesh("panel", *quad((-0.15, 0.4, -1.9), (0.3, 0, 0), (0, 0.3, 0)), material=glow)
    b.add_point_light("bulb", LIGHT, (1, 1, 1), CANDELA)
    path = tmp_path_factory.mktemp("scene") / "test.glb"
    path.write_bytes(b.to_glb())
    return Sampler(path)


@pytest.fixture(scope="module")
def sample(sampler):
    cam = Camera.look_at((0, 2.2, 2.6), (0, 0.2, -0.6), fov=55, aspect=W / H)
    return sampler.render(cam, W, H, spp=32, seed=7)


@pytest.fixture(scope="module")
def converged(sampler, sample):
    return sampler.render(sample.camera, W, H, spp=256, seed=99)


def _checker_albedo(pos):
    # UV (0,0) at corner (-2, 0, 2); u along +x, v along -z, 8 cells over 4 m
    u, v = (pos[..., 0] + 2) / 4, (2 - pos[..., 2]) / 4
    cells = (np.floor(u * 8) + np.floor(v * 8)) % 2 == 1
    dark, bright = (srgb_to_linear(np.array(c / 255.0)) for c in CHECKER_SRGB[::-1])
    return np.where(cells, bright, dark), cells


def _floor(sample):
    return sample.hit & (np.abs(sample.position[..., 1]) < 1e-3)


def test_variant_is_the_fastest_that_works():
    assert select_variant() in ("cuda_ad_rgb", "llvm_ad_rgb")  # never scalar on a machine set up by scripts/setup


def test_texture_is_visible_in_albedo(sample):
    floor = _floor(sample)
    expected, cells = _checker_albedo(sample.position)
    # pixels whose whole 3x3 neighbourhood lies in one square: no filtering across a checker edge
    inside = interior(floor & cells) | interior(floor & ~cells)
    assert inside.sum() > 1000
    got, want = sample.albedo[inside][:, 0], expected[inside]
    # distant pixels span several texels, so a few still straddle a filtered edge
    assert np.mean(np.abs(got - want) <= 0.02 * want + 1e-4) > 0.97
    for square in (cells, ~cells):
        sel = inside & square
        assert np.median(sample.albedo[sel][:, 0]) == pytest.approx(float(expected[sel][0]), rel=0.01)


def test_emissive_surface_is_in_emission_and_nowhere_else(sample):
    panel = sample.hit & (np.abs(sample.position[..., 2] + 1.9) < 1e-3)
    assert panel.sum() > 10
    np.testing.assert_allclose(sample.emission[panel & interior(panel)], np.broadcast_to(EMIT, (int((panel & interior(panel)).sum()), 3)), rtol=1e-4)
    assert np.abs(sample.emission[_floor(sample)]).max() < 1e-6


def test_light_falls_off_from_the_point_light(converged):
    """Irradiance estimate on a Lambertian floor is E/π = I·cosθ/(π d²), the inverse-square law.
    (Each path picks one of the two emitters, so the point light's share is noisy at low spp.)"""
    sample = converged
    floor = _floor(sample) & interior(_floor(sample))
    d = sample.position - LIGHT
    dist = np.linalg.norm(d, axis=-1)
    cos = LIGHT[1] / dist
    expected = CANDELA * cos / (math.pi * dist**2)
    got = sample.irradiance.mean(-1)
    ratio = got[floor] / expected[floor]
    # the emissive panel adds a little; nothing else lights the floor
    assert np.median(ratio) == pytest.approx(1.0, abs=0.03)
    # averaged over rings of equal distance, the estimate follows I·cosθ/(π d²) from near to far
    rings = np.digitize(dist[floor], np.quantile(dist[floor], np.linspace(0, 1, 7)[1:-1]))
    for ring in range(6):
        assert np.mean(ratio[rings == ring]) == pytest.approx(1.0, abs=0.05), ring
    assert expected[floor].max() / expected[floor].min() > 4  # the view spans a real falloff


def test_irradiance_is_finite_and_invalid_where_rays_miss(sample):
    assert np.isfinite(sample.irradiance).all() and (sample.irradiance >= 0).all()
    missed_everywhere = ~sample.hit & (sample.albedo.max(-1) == 0)
    assert missed_everywhere.sum() > 100 and not sample.valid[missed_everywhere].any()
    assert (sample.irradiance[~sample.valid] == 0).all()
    # the black panel floats in the void: no albedo and no valid neighbour to borrow from
    panel = sample.hit & (np.abs(sample.position[..., 2] + 1.9) < 1e-3) & (sample.albedo.max(-1) == 0)
    assert panel.sum() > 10 and not sample.valid[panel].any()
    assert (sample.depth[~sample.hit] == 0).all() and (sample.depth[sample.hit] > 0).all()


def test_same_seed_is_deterministic_and_refinement_accumulates(sampler, sample, converged):
    again = sampler.render(sample.camera, W, H, spp=32, seed=7)
    np.testing.assert_array_equal(again.radiance, sample.radiance)
    refined = sampler.refine(sample, 32)
    assert refined.spp == 64 and refined.passes == 2
    assert not np.array_equal(refined.radiance, sample.radiance)
    # averaging a second independent pass shrinks the noise: compare to a 256 spp estimate
    reference = converged
    err = lambda s: np.mean((s.radiance - reference.radiance) ** 2)
    assert err(refined) < 0.75 * err(sample)


def test_estimate_irradiance_handles_zero_albedo_channels():
    L = np.array([[[0.4, 0.0, 0.0], [0.0, 0.0, 0.0]]], np.float32)
    alb = np.array([[[0.5, 0.0, 0.0], [0.0, 0.0, 0.0]]], np.float32)
    hit = np.array([[True, False]])
    irr, valid = estimate_irradiance(L, np.zeros_like(L), alb, hit)
    np.testing.assert_allclose(irr[0, 0], [0.8, 0.8, 0.8], rtol=1e-6)  # grey fill for undefined channels
    assert valid.tolist() == [[True, False]] and irr[0, 1].tolist() == [0, 0, 0]


def test_black_surfaces_borrow_irradiance_from_valid_neighbours():
    L = np.full((5, 5, 3), 0.2, np.float32)
    alb = np.full((5, 5, 3), 0.5, np.float32)
    alb[1:4, 1:4] = 0  # a black square inside a grey surface
    hit = np.ones((5, 5), bool)
    irr, valid = estimate_irradiance(L, np.zeros_like(L), alb, hit)
    assert valid.all()
    np.testing.assert_allclose(irr, 0.4, rtol=1e-6)


def test_spot_and_directional_lights_point_where_glTF_says(tmp_path):
    b = GltfBuilder()
    grey = b.add_material("grey", base_color=(0.5, 0.5, 0.5))
    b.add_mesh("floor", *quad((-3, 0, 3), (6, 0, 0), (0, 0, -6)), material=grey)
    b.add_spot_light("spot", (1.5, 2.0, 0), (0, -1, 0), (1, 1, 1), 20.0, 0.15, 0.25)
    sun = np.array([0.0, -1.0, -1.0]) / math.sqrt(2)
    b.add_directional_light("sun", sun, (1, 1, 1), 2.0)
    path = tmp_path / "lights.glb"
    path.write_bytes(b.to_glb())
    cam = Camera.look_at((0, 6, 0.01), (0, 0, 0), up=(0, 0, -1), fov=60)
    s = Sampler(path).render(cam, 48, 48, spp=1024, seed=1)  # each path picks one of the two lights
    irr = s.irradiance.mean(-1)

    def at(x, z):
        d = np.linalg.norm(s.position[..., [0, 2]] - [x, z], axis=-1)
        return float(np.mean(irr[(d < 0.12) & s.hit]))

    sun_only = 2.0 * math.cos(math.radians(45)) / math.pi
    assert at(-1.5, 0) == pytest.approx(sun_only, rel=0.05)  # outside the cone: the sun alone
    assert at(1.5, 0) == pytest.approx(sun_only + 20.0 / (math.pi * 4.0), rel=0.05)  # under the spot


def test_irradiance_carries_no_texture_on_the_rooms_brick_wall():
    """eq. 4 divides the albedo out: radiance follows the bricks, irradiance does not."""
    from srssis.scene import registry

    scene = load_gltf(registry.builtin_path("room"))
    s = Sampler(scene).render(scene.poses["default"], 100, 100, spp=32, seed=1)
    back = s.position[..., 2][s.hit].min()
    wall = s.hit & (s.normal[..., 2] > 0.99) & (s.position[..., 2] < back + 0.01)
    assert wall.sum() > 2000
    albedo, radiance, irradiance = (a.mean(-1)[wall] for a in (s.albedo, s.radiance, s.irradiance))
    assert albedo.std() / albedo.mean() > 0.15  # the wall is textured
    assert np.corrcoef(albedo, radiance)[0, 1] > 0.2
    assert abs(np.corrcoef(albedo, irradiance)[0, 1]) < 0.08


@pytest.mark.parametrize("kind", ["constant", "image"])
def test_environment_lights_the_scene_and_fills_the_sky(tmp_path, kind):
    b = GltfBuilder()
    white = b.add_material("white", base_color=(0.6, 0.6, 0.6))
    b.add_mesh("floor", *quad((-50, 0, 50), (100, 0, 0), (0, 0, -100)), material=white)
    if kind == "constant":
        b.set_environment(constant=(0.25, 0.5, 1.0), strength=2.0)
    else:  # a uniform image (sRGB 188 ≈ linear 0.5): same integral as a constant, through the image path
        b.set_environment(image=b.add_texture(np.full((16, 32, 3), 188, np.uint8), "sky"), strength=1.0)
    path = tmp_path / f"{kind}.glb"
    path.write_bytes(b.to_glb())
    cam = Camera.look_at((0, 1.5, 0), (0, 1.6, -4), fov=70)  # half floor, half sky
    s = Sampler(path).render(cam, 48, 48, spp=128, seed=2)
    sky = np.array([0.5, 1.0, 2.0]) if kind == "constant" else np.full(3, float(srgb_to_linear(np.array(188 / 255))))
    np.testing.assert_allclose(np.median(s.emission[~s.hit], axis=0), sky, rtol=1e-3)
    assert not s.valid[~s.hit & (s.albedo.max(-1) == 0)].any()
    # an open floor under a uniform sky receives E = π·L, so eq. 4 gives I = L
    near = s.hit & (np.linalg.norm(s.position - [0, 0, -1.5], axis=-1) < 1.2)
    np.testing.assert_allclose(s.irradiance[near].mean(0), sky, rtol=0.05)


def test_a_progressive_render_stops_at_the_pass_whose_progress_raises(sampler, sample):
    class Stop(Exception):
        pass

    passes = []

    def progress(done, total):
        if done >= 32:
            raise Stop

    with pytest.raises(Stop):
        sampler.render_progressive(sample.camera, 24, 16, 128, seed=1, progress=progress, on_pass=passes.append)
    assert [s.spp for s in passes] == [32]  # the first of four passes, and no other


def test_large_renders_go_in_passes_of_bounded_cost():
    from srssis.render.sampler import PASS_SPP, STILL_PASS_COST, progressive_plan

    assert progressive_plan(128, 128, 80) == [PASS_SPP, PASS_SPP, 16]  # up to 128²: 32 spp a pass
    assert progressive_plan(256, 256, 20) == [8, 8, 4]  # a 256² pass of 32 spp held live sessions 6-9 s here
    plan = progressive_plan(512, 512, 32)
    assert sum(plan) == 32 and all(512 * 512 * n <= STILL_PASS_COST for n in plan)
    assert progressive_plan(1024, 1024, 3) == [1, 1, 1]  # one pass of 32 spp here held the render thread 28-57 s
    assert progressive_plan(4096, 4096, 3) == [1, 1, 1]  # one spp is the least a pass can be
