"""The shader against its NumPy twin (srssis.twin.superres) on fixed inputs: a textured scene, two
real Mitsuba samples from two cameras, and a present camera that moved past both."""

from dataclasses import replace

import numpy as np
import pytest

from srssis.bench.albedo import client_materials, surface_inputs
from srssis.bench.client import draw_and_read, open_client, read_buffer, read_sample_buffers, sample_message
from srssis.stream import codec
from srssis.camera import Camera
from srssis.stream.display import srgb8, to_display
from srssis.scene.gltf import load_gltf
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.twin.footprint import surface_buffers
from srssis.twin.superres import INNER, OUTER, Params, SampleFrame, ViewBuffers, blend_samples, filter_sample

W, H, SCALE = 160, 120, 2
SCENE = "room"


def _moved(cam: Camera, dx, dz, yaw_deg) -> Camera:
    m = cam.matrix.copy()
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    m[:3, :3] = m[:3, :3] @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    m[:3, 3] += m[:3, 0] * dx - m[:3, 2] * dz
    return cam.model_copy(update={"matrixWorld": m.T.ravel().tolist()})


@pytest.fixture(scope="module")
def inputs():
    scene = load_gltf(registry.builtin_path(SCENE))
    start = scene.poses["default"]
    sampler = Sampler(scene)
    older = sampler.render(_moved(start, -0.3, 0.0, 4), W // SCALE, H // SCALE, spp=32, seed=1)
    newer = sampler.render(start, W // SCALE, H // SCALE, spp=32, seed=2)
    present = _moved(start, 0.45, 0.3, -6).with_aspect(W / H)
    return older, newer, present


@pytest.fixture(scope="module")
def loaded(browser, server, inputs):
    older, newer, present = inputs
    page = browser.new_page()
    open_client(page, server, scene=SCENE, width=W, height=H, msaa=0, scale=SCALE, history=0)  # the paper's filter alone (e2e/test_history.py: with it)
    page.evaluate("(c) => window.srssis.setCamera(c)", present.model_dump())
    for s in (older, newer):
        page.evaluate("(m) => window.srssis.loadSample(m)", sample_message(s, SCENE))
    yield page
    page.close()


def _twin_surface(page, params: Params):
    """Albedo and emission as the twin integrates them over each pixel, from the forward pass's
    uv, uv derivatives and material index, and the scene's own textures."""
    uv, derivatives, covered = surface_inputs(page)
    materials = client_materials(page, registry.builtin_path(SCENE))
    return surface_buffers(uv, derivatives, covered, materials, params.texture_taps, params.texture_texels_per_tap,
                           params.texture_lod_bias)


def _frame(page, which):
    irr, gbuf, meta = read_sample_buffers(page, which)
    return SampleFrame(camera=Camera(**meta["camera"]), irradiance=irr[..., :3].astype(np.float64), gbuffer=gbuf,
                       mean_irradiance=np.asarray(meta.get("mean_irradiance", [0, 0, 0])))


def test_decode_pass_matches_the_codec(loaded, inputs):
    older, newer, _ = inputs
    irr, _, meta = read_sample_buffers(loaded, "newer")
    encoded, mapping = codec.encode(newer.irradiance, codec.mapping_for(meta["imax"])), codec.mapping_for(meta["imax"])
    expected = np.flipud(codec.decode(encoded, mapping))  # Mitsuba rows run down, WebGL rows up
    np.testing.assert_allclose(irr[..., :3], expected, rtol=2e-5, atol=1e-6)


@pytest.mark.parametrize("outer", [True, False])
@pytest.mark.parametrize("interpolate", [True, False])
def test_shader_matches_numpy_twin(loaded, outer, interpolate):
    page = loaded
    alpha = 0.4
    options = page.evaluate("(o) => window.srssis.setOptions(o)", {"outer": outer, "interpolate": interpolate, "alpha": alpha, "view": "final"})
    shader = draw_and_read(page)[..., :3]
    position, normal = (read_buffer(page, n) for n in ("position", "normal"))
    params = Params.from_dict(options)
    albedo, emissive = _twin_surface(page, params)
    view = ViewBuffers(position=position[..., :3], normal=normal[..., :3], albedo=albedo, emissive=emissive,
                       covered=position[..., 3] > 0.5)
    colour, _, cls = blend_samples(view, _frame(page, "older"), _frame(page, "newer"), SCALE, params, alpha=alpha)
    twin = np.flipud(to_display(colour))  # to the image convention of readPixels
    diff = np.abs(twin.astype(int) - shader.astype(int)).max(-1)
    print(f"outer={outer} interp={interpolate}: {(diff <= 2).mean():.5f} within 2/255, max {diff.max()}, inner {(cls == INNER).mean():.3f} outer {(cls == OUTER).mean():.3f}")
    assert view.covered.mean() > 0.95
    assert (diff <= 2).mean() >= 0.999, f"{(diff > 2).sum()} pixels differ by more than 2/255 (max {diff.max()})"
    if outer:
        assert 0 < (cls == OUTER).mean() < 0.5  # the moved camera uncovers surfaces the sample missed
    assert (cls == INNER).mean() > 0.4


@pytest.mark.parametrize("taps", [None, 2, 4])
def test_albedo_footprint_taps_match_the_twin(loaded, taps):
    """The albedo's footprint taps (web/shaders/footprint.glsl) against srssis.twin.footprint: the
    same tap grid, mip levels and trilinear lookups on the textures' mip chains, to 1/255 in sRGB."""
    page = loaded
    defaults = page.evaluate("() => window.srssis.setOptions({})")
    options = page.evaluate("(o) => window.srssis.setOptions(o)", {"texture_taps": taps or defaults["texture_taps"]})
    try:
        albedo, emissive = _twin_surface(page, Params.from_dict(options))
        shader_albedo, shader_emissive = (read_buffer(page, n)[..., :3] for n in ("albedo", "emissive"))
        covered = read_buffer(page, "position")[..., 3] > 0.5
    finally:
        page.evaluate("(n) => window.srssis.setOptions({texture_taps: n})", defaults["texture_taps"])
    diff = np.abs(srgb8(albedo).astype(int) - srgb8(shader_albedo).astype(int)).max(-1)[covered]
    print(f"taps {options['texture_taps']}: {(diff == 0).mean():.5f} exact, {(diff <= 1).mean():.5f} within 1/255, max {diff.max()}")
    assert (diff <= 1).mean() >= 0.999 and diff.max() <= 2
    np.testing.assert_allclose(emissive[covered], shader_emissive[covered], atol=2e-3)


def test_albedo_and_filter_views(loaded):
    page = loaded
    page.evaluate("() => window.srssis.setOptions({view: 'albedo', outer: true})")
    shown = draw_and_read(page)[..., :3].astype(int)
    albedo = np.flipud(read_buffer(page, "albedo")[..., :3])
    assert np.abs(shown - srgb8(albedo).astype(int)).max() <= 1
    page.evaluate("() => window.srssis.setOptions({view: 'filter'})")
    pixels = draw_and_read(page)[..., :3].reshape(-1, 1, 3).astype(int)
    classes = np.rint(255 * np.array([(0.1, 0.75, 0.2), (1.0, 0.55, 0.0), (0.85, 0.1, 0.1), (0, 0, 0)])).astype(int)
    nearest = np.abs(pixels - classes[None]).max(-1)  # within a rounding step of a class colour (or background)
    assert (nearest.min(-1) <= 1).all()
    assert set(np.unique(nearest.argmin(-1))) >= {0, 1, 2}  # inner, outer and none all occur here
    page.evaluate("() => window.srssis.setOptions({view: 'final'})")


@pytest.mark.parametrize("alpha,interpolate", [(1.0, True), (0.4, True), (0.4, False)])
def test_skipped_work_changes_no_pixel(loaded, alpha, interpolate):
    """The conditional path (the older sample only where it is used, the outer ring stopped once it
    can no longer outweigh the inner window) against the always-on path, and the depth pre-pass
    against none, on the same fixed inputs: the same image, the same irradiance."""
    page = loaded
    shown = {}
    for name, conditional, prepass in (("default", True, False), ("always", False, False), ("prepass", True, True)):
        page.evaluate("(o) => window.srssis.setOptions(o)", {"outer": True, "interpolate": interpolate, "alpha": alpha, "view": "final",
                                                            "conditional": conditional, "prepass": prepass})
        shown[name] = draw_and_read(page)[..., :3], read_buffer(page, "irradiance")[..., :3]
    page.evaluate("() => window.srssis.setOptions({conditional: true, prepass: false})")  # the defaults
    image, irr = shown["default"]
    assert irr.max() > 0
    for other in ("always", "prepass"):
        np.testing.assert_array_equal(image, shown[other][0])
        # mix(i0, i1, 1) as i0 + (i1 - i0) may round i1 by an ulp of i0
        np.testing.assert_allclose(irr, shown[other][1], rtol=1e-6, atol=1e-6 * irr.max())


def test_the_conditional_work_is_skipped_on_real_samples(loaded):
    """How much the twin's conditional path skips on these real samples (and that it gives the
    always-on result there too): the ring's taps per pixel and the older sample's share."""
    page = loaded
    options = page.evaluate("() => window.srssis.setOptions({outer: true, interpolate: true, alpha: 1})")
    position, normal = (read_buffer(page, n) for n in ("position", "normal"))
    params = Params.from_dict(options)
    flat = np.zeros(position.shape[:2] + (3,))
    view = ViewBuffers(position=position[..., :3], normal=normal[..., :3], albedo=flat + 0.5, emissive=flat, covered=position[..., 3] > 0.5)
    ring, blend = {}, {}
    _, cls = filter_sample(view, _frame(page, "newer"), SCALE, params, stats=ring)
    colour = blend_samples(view, _frame(page, "older"), _frame(page, "newer"), SCALE, params, stats=blend)[0]
    full = blend_samples(view, _frame(page, "older"), _frame(page, "newer"), SCALE, replace(params, conditional=False))[0]
    np.testing.assert_array_equal(colour, full)
    taps = ring["ring_taps"]
    print(f"ring taps per pixel {taps.mean():.2f} of 16 (all 16 on {(taps == 16).mean():.3f}, outer {(cls == OUTER).mean():.3f}); "
          f"older sample on {blend['older_fraction']:.3f} of pixels")
    assert taps.mean() < 8 and blend["older_fraction"] < 0.2
