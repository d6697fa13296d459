"""The MSAA pass over centre-shaded colours (SuperResolutionPass `centres`, centres.glsl) against its
twin (srssis.twin.centres) on a real scene and samples, and the MSAA frame it draws against the one
that shades every fragment."""

import numpy as np
import pytest

from srssis.bench.albedo import client_materials
from srssis.bench.client import draw_and_read, open_client, read_buffer, read_composed, sample_message
from srssis.stream.display import srgb8
from srssis.twin.footprint import surface_buffers
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.gltf import load_gltf
from srssis.twin.centres import HIDDEN, NEIGHBOUR, OWN, SHADE, Fragments, resolve, surface_key

W, H, SCALE = 160, 120, 2
SCENE = "room"


@pytest.fixture(scope="module")
def page(browser, server):
    scene = load_gltf(registry.builtin_path(SCENE))
    camera = scene.poses["default"].with_aspect(W / H)
    sample = Sampler(scene).render(camera, W // SCALE, H // SCALE, spp=16, seed=1)
    page = browser.new_page()
    open_client(page, server, scene=SCENE, width=W, height=H, msaa=1, scale=SCALE)
    page.evaluate("(c) => window.srssis.setCamera(c)", camera.model_dump())
    page.evaluate("(m) => window.srssis.loadSample(m)", sample_message(sample, SCENE))
    yield page
    page.close()


def test_each_fragment_takes_the_centre_the_twin_chooses(page):
    """Fragments off their centres (the camera moved by (0.3, 0.15) px): which centre each takes,
    and how, as the twin decides from the same surfaces; and the colour it then shows: its own
    centre's, else its own material under the lighting centre's irradiance."""
    centres = {n: read_buffer(page, n) for n in ("inverse_depth", "uv", "normal")}
    own = {n: read_composed(page, n) for n in ("inverse_depth", "uv", "uv_derivatives", "normal")}
    covered = own["inverse_depth"][..., 3] > 0.5
    drawn = centres["inverse_depth"][..., 3] > 0.5
    key = surface_key(centres["inverse_depth"][..., 3], centres["normal"][..., :3])
    surface = np.concatenate([centres["uv"][..., :2], key[..., None], centres["inverse_depth"][..., :1]], -1) * drawn[..., None]
    fragments = Fragments(inverse=own["inverse_depth"][..., 0], dinv=own["inverse_depth"][..., 1:3], uv=own["uv"][..., :2],
                          duv_dx=own["uv_derivatives"][..., :2], duv_dy=own["uv_derivatives"][..., 2:], ids=own["inverse_depth"][..., 3], normal=own["normal"][..., :3])
    offset, how, light = resolve(fragments, surface)
    chosen = read_composed(page, "centre")
    shader_how = np.rint(chosen[..., 2]).astype(int)
    index = np.rint(chosen[..., 3]).astype(int)
    shader_light = np.stack([index % 3 - 1, index // 3 - 1], -1)
    same = (shader_how == how) & (np.rint(chosen[..., :2]).astype(int) == offset).all(-1) & (shader_light == light).all(-1)
    print({name: float((shader_how[covered] == k).mean()) for name, k in (("own", OWN), ("neighbour", NEIGHBOUR), ("hidden", HIDDEN), ("shade", SHADE))})
    assert same[covered].mean() >= 0.995  # float32 against float64 at the tolerance's edge
    assert {OWN, NEIGHBOUR, SHADE} <= set(np.unique(shader_how[covered]))
    # the colour: its own centre's, else its own material lit by the lighting centre's irradiance
    colours, irradiance = read_buffer(page, "colour"), read_buffer(page, "irradiance")
    shown, albedo, emissive = (read_composed(page, n) for n in ("colour", "albedo", "emissive"))
    ys, xs = np.nonzero(covered)
    cy, cx = ys + np.rint(chosen[ys, xs, 1]).astype(int), xs + np.rint(chosen[ys, xs, 0]).astype(int)
    ly, lx = ys + shader_light[ys, xs, 1], xs + shader_light[ys, xs, 0]
    lit = emissive[ys, xs, :3] + albedo[ys, xs, :3] * irradiance[ly, lx, :3]
    expected = np.where((shader_how[ys, xs] == OWN)[:, None], colours[cy, cx, :3], lit)
    np.testing.assert_allclose(shown[ys, xs, :3], expected, rtol=2 ** -9, atol=1e-5)  # through half floats


def test_an_edge_fragments_own_material_is_one_trilinear_lookup(page):
    """Where another centre stands in, the fragment's albedo is its texture at the footprint's level
    (footprintTap), as srssis.twin.footprint takes one tap, to 1/255 in sRGB."""
    uv, derivatives = read_composed(page, "uv"), read_composed(page, "uv_derivatives")
    covered = uv[..., 3] > 0.5
    albedo, _ = surface_buffers(uv, derivatives, covered, client_materials(page, registry.builtin_path(SCENE)), taps=1)
    edge = covered & (np.rint(read_composed(page, "centre")[..., 2]) != OWN)
    diff = np.abs(srgb8(albedo).astype(int) - srgb8(read_composed(page, "albedo")[..., :3]).astype(int)).max(-1)[edge]
    print(f"{edge.sum()} fragments: {(diff <= 1).mean():.4f} within 1/255, max {diff.max()}")
    assert edge.sum() > 100
    assert (diff <= 1).mean() >= 0.995 and diff.max() <= 3


def _edges(page) -> np.ndarray:
    """Pixels (rows top-down, as read_pixels) within one pixel of a silhouette, a material's edge or a
    uv seam, from the centres' surface."""
    inv, uv = read_buffer(page, "inverse_depth"), read_buffer(page, "uv")
    ident, depth = inv[..., 3], inv[..., 0]
    duv = np.abs(read_buffer(page, "uv_derivatives")).max(-1)
    edge = np.zeros(ident.shape, bool)
    for axis in (0, 1):
        for shift in (1, -1):
            other = lambda a: np.roll(a, shift, axis)  # noqa: E731
            edge |= (other(ident) != ident) | (np.abs(other(depth) - depth) > 0.02 * depth)
            edge |= np.abs(other(uv[..., :2]) - uv[..., :2]).max(-1) > 4 * np.maximum(duv, other(duv))
    near = edge.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            near |= np.roll(edge, shift, axis)
    return near[::-1]


def test_the_msaa_frame_differs_from_shading_every_fragment_only_at_edges(page):
    """The final MSAA frame with `centres` and without (every fragment shaded): the same but within
    a pixel of a silhouette, a material's edge or a uv seam."""
    frames = {}
    for centres in (False, True):
        page.evaluate("(c) => window.srssis.setOptions({centres: c})", centres)
        frames[centres] = draw_and_read(page)[..., :3].astype(int)
    page.evaluate("() => window.srssis.setOptions({centres: false})")
    diff = np.abs(frames[True] - frames[False]).max(-1)
    edges = _edges(page)
    print(f"pixels that differ {(diff > 1).mean():.4f} (edges {edges.mean():.3f}), mean {diff.mean():.3f}, max {diff.max()}, "
          f"off the edges {(diff[~edges] > 1).mean():.5f}")
    assert frames[True].std() > 10  # a scene, not a blank frame
    assert (diff[~edges] > 1).mean() <= 0.002
    assert (diff > 1).mean() >= 0.005  # edges do differ: the test can see the pass
