"""Texel-centred sample buffers (srssis.render.centred): every path of a texel leaves through its
centre, so a silhouette texel's albedo, radiance and irradiance are those of the one surface its
pixel-centre G-buffer names, where the jittered film mixes the two surfaces."""

import hashlib
import json
import math

import numpy as np
import pytest

from scene_fixtures import interior, quad
from srssis.bench.references import FORMAT, ReferenceSpec, reference_radiance, reference_sample
from srssis.camera import Camera, project
from srssis.render import centred
from srssis.render.sampler import Sampler, pass_seed, pass_spp_for
from srssis.render.variant import select_variant
from srssis.scene import registry
from srssis.scene.builders.gltf_builder import GltfBuilder

pytestmark = pytest.mark.skipif(select_variant().startswith("scalar"), reason="texel-centred paths need vectorised rays")

PANEL = np.array([0.8, 0.25, 0.1])  # albedos far apart per channel: a mix of the two is neither
WALL = np.array([0.15, 0.5, 0.7])
EMIT = np.array([4.0, 3.0, 1.0])  # a black emitter on the wall
W, H = 48, 36
SPP = 256


@pytest.fixture(scope="module")
def scene_path(tmp_path_factory):
    """A panel (z = 0, rolled 20° so its edges cross texels at every offset) before a wall (z = −2)
    with an emitter on it (z = −1.95), over a floor that bounces light back up, lit by a point
    light near the camera: the panel's irradiance is ≈ 3× the wall's."""
    b = GltfBuilder()
    panel, wall = b.add_material("panel", base_color=PANEL), b.add_material("wall", base_color=WALL)
    a = math.radians(20)
    u, v = 1.2 * np.array([math.cos(a), math.sin(a), 0]), 1.2 * np.array([-math.sin(a), math.cos(a), 0])
    b.add_mesh("panel", *quad(-(u + v) / 2, u, v), material=panel)
    b.add_mesh("wall", *quad((-4, -4, -2), (8, 0, 0), (0, 8, 0)), material=wall)
    b.add_mesh("floor", *quad((-4, -1.0, 3), (8, 0, 0), (0, 0, -5)), material=b.add_material("floor", base_color=(0.7, 0.7, 0.7)))
    glow = b.add_material("glow", base_color=(0, 0, 0), emissive=EMIT)
    b.add_mesh("glow", *quad((0.75, 0.2, -1.95), 0.5 * u, 0.5 * v), material=glow)
    b.add_point_light("bulb", (0.4, 0.3, 2.6), (1, 1, 1), 6.0)
    path = tmp_path_factory.mktemp("centred") / "panel.glb"
    path.write_bytes(b.to_glb())
    return path


@pytest.fixture(scope="module")
def sampler(scene_path):
    return Sampler(scene_path, texel_centre=True)


@pytest.fixture(scope="module")
def camera():
    return Camera.look_at((0, 0, 3), (0, 0, 0), fov=40, aspect=W / H)


@pytest.fixture(scope="module")
def centre(sampler, camera):
    return sampler.render(camera, W, H, SPP, seed=3)


@pytest.fixture(scope="module")
def jitter(sampler, camera):
    return sampler.texel_centred(False).render(camera, W, H, SPP, seed=3)


def _on_panel(sample):
    return sample.hit & (np.abs(sample.position[..., 2]) < 1e-3)


def _on_glow(sample):
    return sample.hit & (np.abs(sample.position[..., 2] + 1.95) < 1e-3)


def _silhouette(sample):
    """Panel texels (by the G-buffer) with a wall texel among their 4 neighbours."""
    panel = _on_panel(sample)
    return panel & ~interior(panel)


def test_the_switch_and_its_sibling(sampler):
    assert sampler.texel_centre and not sampler.texel_centred(False).texel_centre
    assert sampler.texel_centred(True) is sampler
    sibling = sampler.texel_centred(False)
    assert sampler.texel_centred(False) is sibling and sibling.scene is sampler.scene
    assert sibling.texel_centred(False) is sibling


def test_the_gbuffer_is_the_same_either_way(centre, jitter):
    np.testing.assert_array_equal(centre.normal, jitter.normal)
    np.testing.assert_array_equal(centre.position, jitter.position)


def test_silhouette_albedo_and_emission_are_the_pixel_centre_surfaces(centre, jitter):
    panel, glow = _on_panel(centre), _on_glow(centre)
    floor = centre.hit & (np.abs(centre.position[..., 1] + 1.0) < 1e-3)
    assert centre.hit.all() and glow.sum() > 20 and floor.sum() > 20
    expected = np.where(panel[..., None], PANEL, np.where(glow[..., None], 0.0, np.where(floor[..., None], 0.7, WALL)))
    np.testing.assert_allclose(centre.albedo, expected, atol=1e-5)  # every texel, its silhouettes included
    np.testing.assert_allclose(centre.emission, np.where(glow[..., None], EMIT, 0.0), rtol=1e-5)
    # the jittered film averages both surfaces on a silhouette: the checks above have teeth
    mixed = np.abs(jitter.albedo - expected).max(-1) > 0.05
    assert mixed[_silhouette(centre)].sum() >= 10 and not mixed[interior(interior(panel))].any()
    outline = glow & ~interior(glow)
    assert (np.abs(jitter.emission - EMIT).max(-1) > 0.1)[outline].sum() >= 5


def test_emission_and_albedo_are_exact_from_the_first_pass(sampler, camera, centre):
    one = sampler.render(camera, W, H, 1, seed=12)
    np.testing.assert_array_equal(one.albedo, centre.albedo)
    np.testing.assert_array_equal(one.emission, centre.emission)


def test_radiance_agrees_with_the_jittered_film_inside_surfaces(sampler, camera, centre, jitter):
    """Away from silhouettes a texel's centre paths and its jittered paths estimate the same
    radiance: the same totals, and they differ by about as much as two jittered renders do."""
    panel, glow = _on_panel(centre), _on_glow(centre)
    inside = interior(interior(panel)) | interior(interior(~panel & ~glow))
    assert inside.sum() > 0.6 * W * H
    np.testing.assert_allclose(centre.radiance[inside].sum(0) / jitter.radiance[inside].sum(0), 1.0, atol=0.02)
    other = sampler.texel_centred(False).render(camera, W, H, SPP, seed=4)
    mse = lambda a, b: float(np.mean((a.radiance[inside] - b.radiance[inside]) ** 2))  # noqa: E731
    assert mse(centre, jitter) < 1.3 * mse(other, jitter)  # within the paths' noise (a hard shadow edge or two aside)


def _neighbour_estimate(sample, mask, irr):
    """Per texel of mask: the mean irradiance of the panel-interior texels within 2 of it."""
    panel = _on_panel(sample)
    inside = interior(interior(panel))
    out = []
    for y, x in zip(*np.nonzero(mask)):
        win = (slice(max(0, y - 2), y + 3), slice(max(0, x - 2), x + 3))
        near = inside[win]
        out.append(irr[win][near].mean(0) if near.any() else np.full(3, np.nan))
    return np.array(out)


@pytest.mark.parametrize("mode", ["centre", "jitter"])
def test_silhouette_irradiance_is_the_named_surfaces(mode, centre, jitter):
    """A silhouette texel whose centre is on the panel gets the panel's irradiance (that of its
    interior neighbours) when centred; jittered, the ratio of two surfaces' mixes is neither's."""
    sample = centre if mode == "centre" else jitter
    edge = _silhouette(centre)
    irr = sample.raw_irradiance
    expected = _neighbour_estimate(centre, edge, irr)
    known = ~np.isnan(expected).any(-1)
    assert known.sum() >= 20
    err = (np.abs(irr[edge][known] - expected[known]) / expected[known]).max(-1)
    if mode == "centre":  # within the paths' noise (≈ 7 % a texel here)
        assert np.median(err) < 0.08 and np.quantile(err, 0.9) < 0.15
    else:  # what the centred paths fix
        assert np.quantile(err, 0.9) > 0.3


def test_refinement_is_the_progressive_average(sampler, camera):
    first = sampler.render(camera, W, H, 8, seed=5)
    second = sampler.render(camera, W, H, 8, seed=pass_seed(5, 1))
    assert not np.allclose(first.radiance, second.radiance, rtol=1e-3)  # passes take new paths
    refined = sampler.refine(first, 8)
    assert (refined.spp, refined.passes) == (16, 2)
    np.testing.assert_allclose(refined.radiance, (first.radiance + second.radiance) / 2, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(refined.albedo, first.albedo, rtol=1e-6)
    again = sampler.render(camera, W, H, 8, seed=5)
    np.testing.assert_array_equal(again.radiance, first.radiance)  # deterministic per seed


def test_launches_in_chunks_are_independent_paths(sampler, camera, centre, monkeypatch):
    """Past MAX_RAYS a pass splits into launches of whole spp per texel, each its own seed: the mean
    of the chunks is a 64 spp estimate, no noisier than one launch of 64."""
    view_pixels = 48 * 48  # the padded film (shapes.padded_side)
    monkeypatch.setattr(centred, "MAX_RAYS", view_pixels * 16)
    assert centred.spp_per_launch(view_pixels, 64) == 16
    chunked = sampler.render(camera, W, H, 64, seed=21)
    monkeypatch.undo()
    whole = sampler.render(camera, W, H, 64, seed=21)
    np.testing.assert_array_equal(chunked.albedo, whole.albedo)
    err = lambda s: float(np.mean((s.radiance - centre.radiance) ** 2))  # noqa: E731
    assert err(chunked) < 1.5 * err(whole) and err(whole) < 1.5 * err(chunked)
    assert not np.array_equal(chunked.radiance, whole.radiance)


def test_no_centre_ray_slips_through_a_shared_edge():
    """Exact texel centres of cornell's symmetric view land exactly on its walls' triangle edges at
    many sizes (and such rays miss); the nudged centres hit a wall, the light or a block everywhere."""
    cornell = Sampler(registry.resolve("cornell"), texel_centre=True)
    cam = cornell.scene.poses["default"]
    for n in (24, 32, 48):
        s = cornell.render(cam, n, n, 1, seed=1)
        assert ((s.albedo.max(-1) > 0) | (s.emission.max(-1) > 0)).all(), n


def test_chunk_seeds_repeat_no_other_passes_seed():
    seed = 11
    passes = {pass_seed(seed, k) for k in range(4096)}
    assert centred.chunk_seed(seed, 0) == seed
    chunks = {centred.chunk_seed(pass_seed(seed, p), k) for p in range(64) for k in range(1, 64)}
    assert len(chunks) == 63 * 64 and not chunks & passes


def test_reference_keys_are_unchanged_unless_centred(scene_path, camera):
    """A reference stays jittered, cached under the name it had before the switch existed; a
    texel-centred sample frame is cached under another."""
    spec = ReferenceSpec.of(scene_path, camera, W, H, seed=7)
    ident = {"format": FORMAT, "pass_spp": pass_spp_for(W, H), "scene": spec.scene_hash, "camera": spec.camera.model_dump(),
             "width": W, "height": H, "seed": 7, "max_depth": spec.max_depth}
    assert not spec.texel_centre
    assert spec.series == hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:24]
    assert ReferenceSpec.of(scene_path, camera, W, H, seed=7, texel_centre=True).series != spec.series


def test_a_reference_is_jittered_whatever_the_samplers_default(scene_path, camera, sampler, tmp_path, monkeypatch):
    """References stay anti-aliased pixel averages even through a texel-centred sampler; a sample
    frame asked for texel-centred (the bench's) is the centred render, cached apart."""
    monkeypatch.setenv("SRSSIS_CACHE", str(tmp_path))
    ref = reference_radiance(scene_path, camera, W, H, 16, seed=5, sampler=sampler)
    jittered = sampler.texel_centred(False).render_progressive(camera, W, H, 16, seed=5)
    np.testing.assert_array_equal(ref, jittered.radiance)
    sample = reference_sample(scene_path, camera, W, H, 16, seed=5, sampler=sampler, texel_centre=True)
    np.testing.assert_array_equal(sample.radiance, sampler.render_progressive(camera, W, H, 16, seed=5).radiance)
    assert not np.array_equal(sample.albedo, jittered.albedo)
    assert len(list((tmp_path / "references").glob("*.npy"))) == 2


@pytest.mark.parametrize("offset", [(0.25, -0.375), (-0.5, 0.5)])
def test_a_jittered_sample_traces_its_texel_centres_under_its_projection(sampler, camera, offset):
    """Jittered samples at rest: every G-buffer point of a jittered sample projects, through its
    jittered camera (the client's setViewOffset), to its own texel's centre (but for CENTRE's
    nudge); through the unjittered camera, to that centre moved by the jitter."""
    sample = sampler.render(camera.with_jitter(offset), W, H, 4, seed=3)
    assert sample.camera.jitter == list(offset)
    hit = sample.hit
    rows, cols = np.nonzero(hit)
    centres = np.stack([cols + 0.5, H - 1 - rows + 0.5], -1)
    nudge = np.array([centred.CENTRE[0] - 0.5, 0.5 - centred.CENTRE[1]])
    at = project(sample.camera, sample.position[hit], W, H)[:, :2]
    np.testing.assert_allclose(at, centres + nudge, atol=2e-3)
    plain = project(sample.camera.with_jitter((0, 0)), sample.position[hit], W, H)[:, :2]
    np.testing.assert_allclose(plain, centres + nudge + np.array(offset), atol=2e-3)
    unjittered = sampler.render(camera, W, H, 4, seed=3)
    assert np.abs(unjittered.position[hit & unjittered.hit] - sample.position[hit & unjittered.hit]).max() > 1e-3


def test_a_jittered_sample_needs_centred_rays(scene_path, camera):
    with pytest.raises(ValueError, match="texel-centred"):
        Sampler(scene_path, texel_centre=False).render(camera.with_jitter((0.25, 0)), 8, 8, 1)


# --- a footprint: a jittered grid's paths spread over the display pixel its centre lands on ------

@pytest.fixture(scope="module")
def whole_texel(sampler, camera):
    return sampler.render(camera, W, H, SPP, seed=3, footprint=1.0)


def test_a_one_texel_footprint_is_the_films_pixel(whole_texel, jitter, centre):
    """Spread over the whole texel, the centred paths see what the jittered film's do: the same
    mix of surfaces at every silhouette (albedo and emission within the paths' noise), the same
    radiance; the G-buffer stays the centre ray's."""
    edge = _silhouette(centre)
    mixed = lambda s: np.abs(s.albedo - centre.albedo).max(-1) > 0.05  # noqa: E731
    assert mixed(whole_texel)[edge].sum() >= 10  # no longer the centre's surface alone ...
    assert (mixed(whole_texel) == mixed(jitter))[edge].mean() > 0.9
    np.testing.assert_allclose(whole_texel.albedo, jitter.albedo, atol=0.1)  # ... but the film's mix
    assert np.abs(whole_texel.albedo - jitter.albedo)[edge].mean() < 0.02
    assert np.abs(whole_texel.emission - jitter.emission).mean() < 0.02 * EMIT.max()
    assert abs(whole_texel.radiance.mean() / jitter.radiance.mean() - 1) < 0.01
    np.testing.assert_array_equal(whole_texel.position, centre.position)
    assert whole_texel.footprint == 1.0


def test_a_small_footprint_mixes_only_near_the_edge(sampler, camera, centre, whole_texel):
    """A quarter-texel footprint (a display pixel at x4) mixes surfaces in fewer texels than a whole
    one, and none whose centre lies farther from the panel's edge than the footprint reaches."""
    quarter = sampler.render(camera, W, H, SPP, seed=3, footprint=0.25)
    mixed = lambda s: np.abs(s.albedo - centre.albedo).max(-1) > 0.05  # noqa: E731
    assert 0 < mixed(quarter).sum() < 0.6 * mixed(whole_texel).sum()
    assert not mixed(quarter)[interior(interior(_on_panel(centre)))].any()


def test_a_footprint_averages_a_shadow_edge_as_the_film_does(tmp_path, camera):
    """A hard shadow edge across a wall (an occluder out of view, a point light beside the view):
    in the texels it crosses the centre ray's paths see one side, the footprint's average both,
    as the film's do, within the paths' noise."""
    b = GltfBuilder()
    b.add_mesh("wall", *quad((-4, -4, -2), (8, 0, 0), (0, 8, 0)), material=b.add_material("wall", base_color=WALL))
    b.add_mesh("occluder", *quad((2, -4, -0.5), (0, 8, 0), (0, 0, -1)), material=b.add_material("occluder", base_color=PANEL))
    b.add_point_light("bulb", (3, 0, 1), (1, 1, 1), 20.0)
    path = tmp_path / "edge.glb"
    path.write_bytes(b.to_glb())
    edge_sampler = Sampler(path, texel_centre=True)
    centre, spread = (edge_sampler.render(camera, W, H, SPP, seed=3, footprint=f) for f in (0.0, 1.0))
    film, other = (edge_sampler.texel_centred(False).render(camera, W, H, SPP, seed=s) for s in (3, 4))
    lum = lambda s: s.radiance.mean(-1)  # noqa: E731
    crossed = np.abs(lum(centre) - lum(film)) > 4 * np.median(np.abs(lum(other) - lum(film))) + 0.01
    assert crossed.sum() >= 10 and centre.hit.all()
    to_film = lambda s: np.abs(lum(s) - lum(film))[crossed]  # noqa: E731
    assert np.median(to_film(spread)) < 0.3 * np.median(to_film(centre))


def test_a_footprint_is_kept_by_refinement_and_reproduced_by_its_seed(sampler, camera):
    first = sampler.render(camera, W, H, 8, seed=5, footprint=0.5)
    refined = sampler.refine(first, 8)
    second = sampler.render(camera, W, H, 8, seed=pass_seed(5, 1), footprint=0.5)
    assert refined.footprint == 0.5
    np.testing.assert_allclose(refined.albedo, (first.albedo + second.albedo) / 2, rtol=1e-5, atol=1e-7)
    np.testing.assert_array_equal(sampler.render(camera, W, H, 8, seed=5, footprint=0.5).radiance, first.radiance)


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan])
def test_a_footprint_out_of_range_is_refused(sampler, camera, bad):
    with pytest.raises(Exception, match="footprint"):
        sampler.render(camera, 8, 8, 1, footprint=bad)


def test_a_footprint_is_part_of_a_cached_samples_key(scene_path, camera):
    plain = ReferenceSpec.of(scene_path, camera, W, H, seed=7, texel_centre=True)
    assert ReferenceSpec.of(scene_path, camera, W, H, seed=7, texel_centre=True, footprint=0.0).series == plain.series
    assert ReferenceSpec.of(scene_path, camera, W, H, seed=7, texel_centre=True, footprint=0.5).series != plain.series
