"""The NumPy twin of the albedo's footprint taps (srssis.twin.footprint) on synthetic textures: the
mip chain, GL's lookups, the exact box average, and the taps converging to it."""

import numpy as np
import pytest

from srssis.stream.display import srgb8
from srssis.twin.footprint import (MaterialMaps, MipTexture, bilinear, box_average, footprint_mean, srgb_decode,
                                   surface_buffers, tap_counts, taps_defaults, trilinear)


def _noise(n=16, seed=0) -> np.ndarray:
    return (np.random.default_rng(seed).random((n, n, 3)) * 255).astype(np.uint8)


def _checker(n=64, cell=2) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n]
    return np.where((((x // cell) + (y // cell)) % 2).astype(bool)[..., None], 235, 20).repeat(3, axis=2).astype(np.uint8)


def _square_footprints(density: float, count: int = 48, offset: float = 0.1234, size: int = 64):
    """Axis-aligned pixel footprints `density` texels wide on a size² texture: (uv, dx, dy, rectangle)."""
    d = density / size
    edges = np.arange(count + 1) * d + offset
    u0, v0 = (a.ravel() for a in np.meshgrid(edges[:-1], edges[:-1]))
    uv = np.stack([u0 + d / 2, v0 + d / 2], -1)
    return uv, np.tile([d, 0.0], (len(uv), 1)), np.tile([0.0, d], (len(uv), 1)), (u0, u0 + d, v0, v0 + d)


def test_mip_chain_halves_to_one_texel_and_averages_in_linear_light():
    tex = MipTexture.from_srgb(_checker(8, 1))
    assert [lvl.shape[:2] for lvl in tex.levels] == [(8, 8), (4, 4), (2, 2), (1, 1)]
    mean = (srgb_decode(235) + srgb_decode(20)) / 2  # linear, stored again as an sRGB byte
    np.testing.assert_allclose(tex.levels[1], srgb_decode(srgb8(mean)))
    assert len(MipTexture.from_srgb(_checker(8, 1), mipmapped=False).levels) == 1


def test_mip_chain_of_a_non_square_texture():
    tex = MipTexture.from_srgb(np.zeros((4, 16, 3), np.uint8))
    assert [lvl.shape[:2] for lvl in tex.levels] == [(4, 16), (2, 8), (1, 4), (1, 2), (1, 1)]


def test_bilinear_hits_texel_centres_and_wraps():
    tex = MipTexture.from_srgb(_noise(4))
    level = tex.levels[0]
    centre = np.array([[(2 + 0.5) / 4, (1 + 0.5) / 4]])
    np.testing.assert_allclose(bilinear(level, centre), level[1:2, 2])  # row = v, column = u
    edge = np.array([[0.0, (1 + 0.5) / 4]])  # halfway between the last and the first column
    np.testing.assert_allclose(bilinear(level, edge, "repeat"), (level[1:2, 0] + level[1:2, 3]) / 2)
    np.testing.assert_allclose(bilinear(level, edge, "clamp"), level[1:2, 0])
    np.testing.assert_allclose(bilinear(level, np.array([[1.25, 0.125]]), "repeat"), bilinear(level, np.array([[0.25, 0.125]])))


def test_trilinear_blends_two_levels_and_magnifies_at_level_zero():
    tex = MipTexture.from_srgb(_noise(8))
    uv = np.array([[0.3, 0.7], [0.55, 0.2]])
    np.testing.assert_allclose(trilinear(tex, uv, np.full(2, -2.0)), bilinear(tex.levels[0], uv))
    np.testing.assert_allclose(trilinear(tex, uv, np.full(2, 1.0)), bilinear(tex.levels[1], uv))
    half = 0.5 * (bilinear(tex.levels[1], uv) + bilinear(tex.levels[2], uv))
    np.testing.assert_allclose(trilinear(tex, uv, np.full(2, 1.5)), half)
    np.testing.assert_allclose(trilinear(tex, uv, np.full(2, 99.0)), bilinear(tex.levels[-1], uv))


def test_box_average_is_exact():
    level = MipTexture.from_srgb(_noise(8)).levels[0]
    np.testing.assert_allclose(box_average(level, [0.0], [1.0], [0.0], [1.0])[0], level.reshape(-1, 3).mean(0))
    np.testing.assert_allclose(box_average(level, [1.0], [3.0], [-1.0], [1.0])[0], level.reshape(-1, 3).mean(0))  # wrapped
    # against a fine numerical integral of the bilinear texture over an odd rectangle
    u0, u1, v0, v1 = 0.137, 0.512, 0.66, 0.93
    s = (np.arange(400) + 0.5) / 400
    uu, vv = np.meshgrid(u0 + s * (u1 - u0), v0 + s * (v1 - v0))
    numeric = bilinear(level, np.stack([uu.ravel(), vv.ravel()], -1)).mean(0)
    np.testing.assert_allclose(box_average(level, [u0], [u1], [v0], [v1])[0], numeric, atol=1e-5)


def test_tap_counts_grow_with_the_footprint_up_to_the_limit():
    np.testing.assert_array_equal(tap_counts([0.2, 0.5, 0.51, 1.2, 40.0], 3, 0.5), [1, 1, 2, 3, 3])
    np.testing.assert_array_equal(tap_counts([40.0], 1, 0.5), [1])


@pytest.mark.parametrize("density", [0.7, 2.3, 5.0])
def test_many_taps_converge_to_the_box_average(density):
    tex = MipTexture.from_srgb(_noise(64, seed=3))
    uv, dx, dy, (u0, u1, v0, v1) = _square_footprints(density)
    exact = box_average(tex.levels[0], u0, u1, v0, v1)
    many = footprint_mean(tex, uv, dx, dy, taps=32, texels_per_tap=0.2, lod_bias=0.0)
    assert np.abs(many - exact).max() < 0.02


def test_default_taps_beat_one_lookup_on_a_fine_checker():
    tex = MipTexture.from_srgb(_checker(64, 2))
    for density in (1.3, 3.25):
        uv, dx, dy, (u0, u1, v0, v1) = _square_footprints(density)
        exact = srgb8(box_average(tex.levels[0], u0, u1, v0, v1)).astype(float)
        rms = lambda a: np.sqrt(np.mean((srgb8(a) - exact) ** 2))  # noqa: E731
        taps, one = rms(footprint_mean(tex, uv, dx, dy)), rms(footprint_mean(tex, uv, dx, dy, taps=1))
        assert taps < 0.5 * one, (density, taps, one)


def test_defaults_come_from_the_shared_constants():
    taps, per_tap, bias = taps_defaults()
    assert taps >= 2 and per_tap > 0 and -2 <= bias <= 0


def test_surface_buffers_pick_each_pixels_material():
    tex = MipTexture.from_srgb(np.full((4, 4, 3), 128, np.uint8))
    materials = [MaterialMaps(np.array([1.0, 0.5, 0.25])),
                 MaterialMaps(np.array([0.5, 0.5, 0.5]), map=tex, emissive=np.array([2.0, 0, 0]), emissive_map=tex)]
    uv = np.zeros((2, 2, 4))
    uv[..., 2] = [[0, 1], [1, 0]]
    uv[..., 3] = 1
    derivatives = np.zeros((2, 2, 4))
    derivatives[..., 0] = derivatives[..., 3] = 0.3
    covered = np.array([[True, True], [True, False]])
    albedo, emissive = surface_buffers(uv, derivatives, covered, materials)
    grey = srgb_decode(128)
    np.testing.assert_allclose(albedo[0, 0], [1.0, 0.5, 0.25])
    np.testing.assert_allclose(albedo[0, 1], 0.5 * grey)
    np.testing.assert_allclose(emissive[1, 0], [2 * grey, 0, 0])
    assert not albedo[1, 1].any() and not emissive[0, 0].any()
