"""The sun the client draws (web/passes/SunShadowPass.js, sun.glsl) against its twin
(srssis.twin.sun) with ray-traced visibility, and the final blend with it, in the atrium."""

import numpy as np
import pytest

from srssis.bench.albedo import client_materials, surface_inputs
from srssis.bench.client import draw_and_read, floats, open_client, read_buffer, sample_message
from srssis.camera import Camera
from srssis.render import sun as sun_modes
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.gltf import load_gltf
from srssis.stream.display import to_display
from srssis.twin.footprint import surface_buffers
from srssis.twin.sun import sun_light, sun_of
from srssis.twin.superres import Params, SampleFrame, ViewBuffers, blend_samples

W, H, SCALE = 128, 96, 4
SCENE = "atrium"


@pytest.fixture(scope="module")
def atrium():
    scene = load_gltf(registry.builtin_path(SCENE))
    return scene, Sampler(scene)


@pytest.fixture(scope="module")
def page_with(browser, server, atrium):
    """A page on the atrium showing one sample of the given sun mode."""
    scene, sampler = atrium
    camera = scene.poses["default"].with_aspect(W / H)
    pages = []

    def open_with(mode):
        sample = sampler.render(camera, W // SCALE, H // SCALE, spp=16, seed=3, sun=mode)
        page = browser.new_page()
        pages.append(page)
        open_client(page, server, scene=SCENE, width=W, height=H, msaa=0, scale=SCALE, history=0)
        page.evaluate("(c) => window.srssis.setCamera(c)", camera.model_dump())
        page.evaluate("(m) => window.srssis.loadSample(m)", sample_message(sample, SCENE))
        return page

    yield open_with
    for p in pages:
        p.close()


def _exact_sun(atrium, page):
    """The twin's sun at the page's pixels, with ray-traced visibility, and which pixels are covered."""
    scene, sampler = atrium
    position, normal = (read_buffer(page, n) for n in ("position", "normal"))
    covered = position[..., 3] > 0.5
    toward, irradiance = sun_of(scene)
    visible = sun_modes.visibility(sampler._mi_scene, position[..., :3], normal[..., :3], -toward)
    return sun_light(normal[..., :3], visible * covered, toward, irradiance), visible, covered


def test_the_shadow_map_sun_matches_the_ray_traced_one(atrium, page_with):
    page = page_with(sun_modes.CLIENT)
    shader = read_buffer(page, "sun")[..., :3]
    twin, visible, covered = _exact_sun(atrium, page)
    level = twin.max()
    assert level > 0 and 0.1 < visible[covered].mean() < 0.9  # sun and shadow both in view
    err = np.abs(shader - twin).max(-1) / level
    # away from shadow edges (V the same over the 5 x 5 pixels around: the map's filter and the
    # pixel's taps reach about a pixel) the two agree closely; what is left is contact shadows,
    # where the lookup's offset off the surface (normal_offset_texels) reaches past the corner
    v = np.pad(visible, 2, mode="edge")
    near = range(-2, 3)
    flat = covered & np.all([v[2 + dy:H + 2 + dy, 2 + dx:W + 2 + dx] == visible for dy in near for dx in near], axis=0)
    print(f"within 1 %: {(err[flat] < 0.01).mean():.4f} of flat pixels, {(err[covered] < 0.05).mean():.4f} within 5 % of all")
    assert flat.mean() > 0.6
    assert (err[flat] < 0.01).mean() > 0.99
    assert (err[covered] < 0.05).mean() > 0.96  # the edges themselves: a pixel wide at most


def test_the_sun_is_added_to_the_filtered_irradiance_before_the_albedo(atrium, page_with):
    """The final colour is the twin's blend with the shader's own sun term added."""
    page = page_with(sun_modes.CLIENT)
    options = page.evaluate("() => window.srssis.setOptions({view: 'final'})")
    shader = draw_and_read(page)[..., :3]
    position, normal, sun = (read_buffer(page, n) for n in ("position", "normal", "sun"))
    params = Params.from_dict(options)
    uv, derivatives, covered = surface_inputs(page)
    albedo, emissive = surface_buffers(uv, derivatives, covered, client_materials(page, registry.builtin_path(SCENE)),
                                       params.texture_taps, params.texture_texels_per_tap, params.texture_lod_bias)
    view = ViewBuffers(position=position[..., :3], normal=normal[..., :3], albedo=albedo, emissive=emissive, covered=covered)
    r = page.evaluate("() => window.srssis.readSampleBuffers('newer')")
    frame = SampleFrame(camera=Camera(**r["meta"]["camera"]), irradiance=floats(r["irradiance"], r["width"], r["height"])[..., :3].astype(np.float64),
                        gbuffer=floats(r["gbuffer"], r["width"], r["height"]), mean_irradiance=np.asarray(r["meta"]["mean_irradiance"]))
    sky = atrium[0].environment["radiance"]  # the page's background where nothing was drawn
    colour, _, _ = blend_samples(view, None, frame, SCALE, params, background=sky, sun=sun[..., :3])
    without, _, _ = blend_samples(view, None, frame, SCALE, params, background=sky)
    diff = np.abs(np.flipud(to_display(colour)).astype(int) - shader.astype(int)).max(-1)
    lost = np.abs(np.flipud(to_display(without)).astype(int) - shader.astype(int)).max(-1)
    assert (diff <= 2).mean() >= 0.999, f"{(diff > 2).sum()} pixels differ by more than 2/255 (max {diff.max()})"
    assert (lost > 8).mean() > 0.3  # without the sun the twin is far off: the test sees it


def test_a_sample_with_its_sun_gets_none_from_the_client(page_with):
    page = page_with(sun_modes.SAMPLE)
    assert np.abs(read_buffer(page, "sun")[..., :3]).max() == 0
