"""The client-side upscalers of the radiance-streaming baselines (bilinear, bicubic, FSR 1)."""

import struct
import time

import numpy as np
import pytest
from PIL import Image
from skimage.transform import resize

from srssis.bench.upscale import bicubic, bilinear, easu, fsr1, rcas

METHODS = [bilinear, bicubic, easu, fsr1]


def _smooth(h, w):
    y, x = np.mgrid[0:h, 0:w] / max(h, w)
    return np.stack([0.5 + 0.3 * np.sin(3 * x + 2 * y), 0.5 + 0.3 * np.cos(2 * x - y), 0.4 + 0.2 * x * y], -1)


def _diagonal_edge(n, angle_deg, s=4, lo=0.15, hi=0.85):
    """A hard step edge through the centre rendered at s*n, and its s x s box-downsample."""
    N = n * s
    y, x = np.mgrid[0:N, 0:N] + 0.5
    th = np.radians(angle_deg)
    dist = (x - N / 2) * np.cos(th) + (y - N / 2) * np.sin(th)
    full = np.repeat(np.where(dist > 0, hi, lo)[..., None], 3, -1)
    small = full.reshape(n, s, n, s, 3).mean((1, 3))
    return full, small, dist


def _centres(n_in, n_out):
    return (np.arange(n_out) + 0.5) * n_in / n_out - 0.5


@pytest.mark.parametrize("method", METHODS, ids=lambda m: m.__name__)
def test_shape_dtype_range_and_constant(method):
    img = np.full((13, 17, 3), [0.2, 0.55, 0.9])
    out = method(img, 40, 31)
    assert out.shape == (40, 31, 3) and out.dtype == np.float64
    # RCAS resolves with the shader's medium-precision reciprocal (one Newton step from a
    # bit-trick guess), which moves a flat colour by ~0.2 % relative here (at most ~0.3 %, under one 8-bit step).
    atol = 2.5e-3 if method is fsr1 else 1e-12
    np.testing.assert_allclose(out, np.broadcast_to([0.2, 0.55, 0.9], out.shape), atol=atol)
    if method is fsr1:
        np.testing.assert_allclose(fsr1(img, 40, 31, approx=False), out * 0 + [0.2, 0.55, 0.9], atol=1e-12)
    rnd = np.random.default_rng(1).random((11, 9, 3))
    out = method(rnd, 30, 25)
    assert out.min() >= 0.0 and out.max() <= 1.0


@pytest.mark.parametrize("method", [bilinear, bicubic], ids=lambda m: m.__name__)
def test_identity_at_scale_one(method):
    img = np.random.default_rng(2).random((19, 23, 3))
    np.testing.assert_array_equal(method(img, 19, 23), img)


def test_easu_near_identity_at_scale_one_on_smooth_input():
    img = _smooth(48, 40)
    err = np.abs(easu(img, 48, 40) - img).max()
    assert err < 5e-3


@pytest.mark.parametrize("method", [bilinear, bicubic], ids=lambda m: m.__name__)
def test_linear_ramp_reproduced_in_interior(method):
    h, w, H, W = 16, 20, 53, 71
    y, x = np.mgrid[0:h, 0:w].astype(float)
    coef = np.array([[0.010, 0.012, 0.1], [0.02, -0.008, 0.5], [-0.015, 0.01, 0.6]])  # per channel: a*x + b*y + c
    img = np.stack([a * x + b * y + c for a, b, c in coef], -1)
    assert 0 <= img.min() and img.max() <= 1
    out = method(img, H, W)
    py, px = np.meshgrid(_centres(h, H), _centres(w, W), indexing="ij")
    want = np.stack([a * px + b * py + c for a, b, c in coef], -1)
    # Interior: every tap inside the image (bicubic needs one extra pixel each side).
    inside = (px >= 1) & (px <= w - 2) & (py >= 1) & (py <= h - 2)
    np.testing.assert_allclose(out[inside], want[inside], atol=1e-12)
    # At the border clamp-to-edge flattens the ramp, so the match must not extend there.
    assert np.abs(out - want).max() > 1e-3


def test_bicubic_is_keys_a_minus_half_with_texture_geometry():
    """Pillow's BICUBIC is Keys a = -0.5 with the same pixel-centre geometry; it renormalises at
    the border instead of clamping, so compare away from it. skimage's cubic spline is another
    kernel, so it agrees only closely on a smooth image."""
    img = _smooth(40, 50)
    H, W = 97, 131
    out = bicubic(img, H, W)
    pil = np.stack([np.asarray(Image.fromarray(img[..., c].astype(np.float32), mode="F").resize((W, H), Image.BICUBIC))
                    for c in range(3)], -1)
    m = slice(8, -8)
    np.testing.assert_allclose(out[m, m], pil[m, m], atol=1e-6)
    sk = resize(img, (H, W), order=3, mode="edge", anti_aliasing=False)
    assert np.abs(out - sk)[m, m].max() < 5e-4


def test_bilinear_matches_skimage():
    img = np.random.default_rng(3).random((14, 21, 3))
    sk = resize(img, (45, 50), order=1, mode="edge", anti_aliasing=False)
    np.testing.assert_allclose(bilinear(img, 45, 50), sk, atol=1e-12)


@pytest.mark.parametrize("approx", [True, False])
def test_easu_within_min_max_of_4_nearest(approx):
    h, w, H, W = 37, 53, 100, 90  # non-integer, anisotropic ratios (90 < 53*2)
    img = np.random.default_rng(4).random((h, w, 3))
    out = easu(img, H, W, approx=approx)
    fy = np.floor(_centres(h, H)).astype(int)
    fx = np.floor(_centres(w, W)).astype(int)
    ry = [np.clip(fy + d, 0, h - 1)[:, None] for d in (0, 1)]
    cx = [np.clip(fx + d, 0, w - 1)[None, :] for d in (0, 1)]
    quad = np.stack([img[r, c] for r in ry for c in cx])
    assert np.all(out >= quad.min(0) - 1e-12) and np.all(out <= quad.max(0) + 1e-12)
    # ... and it is not just bilinear: the adaptive kernel differs clearly on noise.
    assert np.abs(out - bilinear(img, H, W)).mean() > 0.01


def test_easu_flip_equivariant():
    img = np.random.default_rng(5).random((20, 24, 3))
    out = easu(img, 80, 96)
    np.testing.assert_allclose(easu(img[:, ::-1], 80, 96), out[:, ::-1], atol=1e-5)
    np.testing.assert_allclose(easu(img[::-1], 80, 96), out[::-1], atol=1e-5)


# A literal per-pixel transcription of FsrEasuF, addressing taps the way the shader does (four
# textureGather footprints from p0 = fp + (1, -1)), as an independent check of the vectorised
# version's tap naming, weights and accumulation.

def _rcp_lo(a, approx):
    if not approx:
        return 1.0 / a if a > 0 else 1.6e38
    (u,) = struct.unpack("<I", struct.pack("<f", a))
    return struct.unpack("<f", struct.pack("<I", (0x7EF07EBB - u) & 0xFFFFFFFF))[0]


def _rsq_lo(a, approx):
    if not approx:
        return a ** -0.5
    (u,) = struct.unpack("<I", struct.pack("<f", a))
    return struct.unpack("<f", struct.pack("<I", (0x5F347D74 - (u >> 1)) & 0xFFFFFFFF))[0]


def _easu_pixel(img, ix, iy, W, H, approx):
    h, w = img.shape[:2]

    def texel(x, y):
        return img[min(max(y, 0), h - 1), min(max(x, 0), w - 1)]

    def gather(X, Y):  # footprint of textureGather at texel corner (X, Y): x, y, z, w
        return [texel(X - 1, Y), texel(X, Y), texel(X, Y - 1), texel(X - 1, Y - 1)]

    ppx = ix * (w / W) + (0.5 * w / W - 0.5)
    ppy = iy * (h / H) + (0.5 * h / H - 0.5)
    fx, fy = np.floor(ppx), np.floor(ppy)
    ppx, ppy = ppx - fx, ppy - fy
    p0 = (int(fx) + 1, int(fy) - 1)
    bczz = gather(*p0)
    ijfe = gather(p0[0] - 1, p0[1] + 2)
    klhg = gather(p0[0] + 1, p0[1] + 2)
    zzon = gather(p0[0], p0[1] + 4)
    b, c = bczz[0], bczz[1]
    i, j, f, e = ijfe
    k, l, hh, g = klhg
    o, n = zzon[2], zzon[3]
    L = {nm: v[2] * 0.5 + (v[0] * 0.5 + v[1]) for nm, v in dict(b=b, c=c, e=e, f=f, g=g, h=hh, i=i, j=j, k=k, l=l, n=n, o=o).items()}
    d = [0.0, 0.0]
    ln = [0.0]

    def setf(wt, lA, lB, lC, lD, lE):
        lenX = _rcp_lo(max(abs(lD - lC), abs(lC - lB)), approx)
        d[0] += (lD - lB) * wt
        ln[0] += min(max(abs(lD - lB) * lenX, 0.0), 1.0) ** 2 * wt
        lenY = _rcp_lo(max(abs(lE - lC), abs(lC - lA)), approx)
        d[1] += (lE - lA) * wt
        ln[0] += min(max(abs(lE - lA) * lenY, 0.0), 1.0) ** 2 * wt

    setf((1 - ppx) * (1 - ppy), L["b"], L["e"], L["f"], L["g"], L["j"])
    setf(ppx * (1 - ppy), L["c"], L["f"], L["g"], L["h"], L["k"])
    setf((1 - ppx) * ppy, L["f"], L["i"], L["j"], L["k"], L["n"])
    setf(ppx * ppy, L["g"], L["j"], L["k"], L["l"], L["o"])
    dx, dy = d
    dirR = dx * dx + dy * dy
    if dirR < 1.0 / 32768.0:
        dirR, dx = 1.0, 1.0
    else:
        dirR = _rsq_lo(dirR, approx)
    dx, dy = dx * dirR, dy * dirR
    length = (ln[0] * 0.5) ** 2
    stretch = (dx * dx + dy * dy) * _rcp_lo(max(abs(dx), abs(dy)), approx)
    len2 = (1 + (stretch - 1) * length, 1 - 0.5 * length)
    lob = 0.5 + ((1 / 4 - 0.04) - 0.5) * length
    clp = _rcp_lo(lob, approx)
    aC, aW = np.zeros(3), 0.0
    for (ox, oy), col in [((0, -1), b), ((1, -1), c), ((-1, 1), i), ((0, 1), j), ((0, 0), f), ((-1, 0), e),
                          ((1, 1), k), ((2, 1), l), ((2, 0), hh), ((1, 0), g), ((1, 2), o), ((0, 2), n)]:
        offx, offy = ox - ppx, oy - ppy
        vx = (offx * dx + offy * dy) * len2[0]
        vy = (offx * -dy + offy * dx) * len2[1]
        d2 = min(vx * vx + vy * vy, clp)
        wt = (25 / 16 * (2 / 5 * d2 - 1) ** 2 - (25 / 16 - 1)) * (lob * d2 - 1) ** 2
        aC += col * wt
        aW += wt
    quad = np.stack([f, g, j, k])
    return np.minimum(quad.max(0), np.maximum(quad.min(0), aC / aW))


@pytest.mark.parametrize("approx", [True, False])
def test_easu_matches_literal_shader_transcription(approx):
    rng = np.random.default_rng(6)
    img = rng.random((6, 7, 3))
    img[:, :3] *= 0.2  # an edge as well as noise
    H, W = 11, 13
    out = easu(img, H, W, approx=approx)
    ref = np.array([[_easu_pixel(img, x, y, W, H, approx) for x in range(W)] for y in range(H)])
    # float32 bit tricks on float64 values: agree to rounding (a float32 ulp can move the guess).
    np.testing.assert_allclose(out, ref, atol=1e-5 if approx else 1e-12)


@pytest.mark.parametrize("angle", [20, 30, 45])
def test_easu_beats_bilinear_on_downsampled_diagonal_edge(angle):
    full, small, dist = _diagonal_edge(48, angle)
    N = full.shape[0]
    band = np.abs(dist) < 6
    band[:12] = band[-12:] = False
    band[:, :12] = band[:, -12:] = False

    def rmse(up):
        return np.sqrt(((up - full)[band] ** 2).mean())

    def settled(up):  # share of edge pixels already within 0.1 of either plateau: edge sharpness
        return (np.minimum(np.abs(up[..., 1] - 0.15), np.abs(up[..., 1] - 0.85)) < 0.1)[band].mean()

    e_bl, e_bc, e_ea = rmse(bilinear(small, N, N)), rmse(bicubic(small, N, N)), rmse(easu(small, N, N))
    # Measured (48 -> 192): bilinear 0.146/0.141/0.143, bicubic 0.136/0.130/0.130,
    # EASU 0.120/0.107/0.100 RMSE at 20/30/45 degrees.
    assert e_ea < 0.9 * e_bl
    assert e_ea < e_bc
    assert settled(easu(small, N, N)) > settled(bilinear(small, N, N)) + 0.08


def test_rcas_properties():
    flat = np.full((9, 10, 3), 0.4)
    np.testing.assert_allclose(rcas(flat, approx=False), flat, atol=1e-12)
    np.testing.assert_allclose(rcas(flat), flat, atol=2.5e-3)
    # A soft step: RCAS steepens it, stays in [0, 1], and fades to identity as the
    # attenuation (stops) grows.
    x = np.arange(32)
    ramp = np.clip((x - 12) / 8, 0, 1) * 0.8 + 0.1
    img = np.repeat(np.broadcast_to(ramp, (8, 32))[..., None], 3, -1)
    sharp = rcas(img, 0.0)
    assert sharp.min() >= 0 and sharp.max() <= 1
    mid = slice(10, 22)
    assert np.abs(np.diff(sharp[4, mid, 0])).max() > np.abs(np.diff(img[4, mid, 0])).max() * 1.05
    assert np.abs(rcas(img, 0.0) - img).max() > np.abs(rcas(img, 2.0) - img).max() > 0
    np.testing.assert_allclose(rcas(img, 30.0, approx=False), img, atol=1e-6)
    np.testing.assert_allclose(fsr1(img, 16, 64, sharpness=1.0), rcas(easu(img, 16, 64), 1.0))


def test_easu_fast_enough():
    img = np.random.default_rng(7).random((128, 128, 3))
    easu(img, 64, 64)
    t = time.perf_counter()
    easu(img, 512, 512)
    assert time.perf_counter() - t < 2.0
