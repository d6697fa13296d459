"""Client-side upscalers for the radiance-streaming baselines: the server streams a low-resolution
display image (tone-mapped, sRGB-encoded, [0, 1], row 0 at the top) and the client upscales it.

Every function takes an image ``(h, w, 3)`` and a target ``(height, width)`` and returns
``(height, width, 3)`` float64 clipped to [0, 1]. All share the sampling geometry of a GPU texture
upscale: output pixel ``x`` has its centre at ``(x + 0.5) * w / W - 0.5`` in input pixel
coordinates (input pixel centres at integers), and taps outside the image clamp to the edge.

- :func:`bilinear`, :func:`bicubic` (Keys cubic convolution, a = -0.5): separable, vectorised.
- :func:`easu`: AMD FidelityFX Super Resolution 1.0 (FSR 1), EASU (Edge-Adaptive Spatial
  Upsampling), MIT licence, Advanced Micro Devices, Inc. This is a re-implementation in NumPy from
  the published algorithm (``ffx_fsr1.h``, ``FsrEasuCon`` / ``FsrEasuF`` / ``FsrEasuSetF`` /
  ``FsrEasuTapF``, 32-bit path), not a copy of AMD's code; it follows the shader step by step,
  vectorised over all output pixels instead of run once per pixel.
- :func:`rcas`: FSR 1's RCAS (Robust Contrast Adaptive Sharpening, ``FsrRcasF``) from the same
  header, likewise re-implemented; :func:`fsr1` is ``rcas(easu(...))``, the full FSR 1 chain.

FSR 1 expects perceptual (gamma/sRGB-encoded) input, so EASU and RCAS work directly on the
sRGB-encoded values they are given, with no linearisation.

By default (``approx=True``) the EASU/RCAS paths reproduce the shader's cheap bit-trick
approximations from ``ffx_a.h`` (``APrxLoRcpF1``, ``APrxLoRsqF1``, ``APrxMedRcpF1``) on float32
bit patterns, so the output tracks what the GPU computes; ``approx=False`` uses exact
reciprocals and square roots instead.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bilinear", "bicubic", "easu", "rcas", "fsr1"]

KEYS_A = -0.5  # Keys (1981) cubic convolution parameter; -0.5 reproduces quadratics
RCAS_LIMIT = 0.25 - 1.0 / 16.0  # FSR_RCAS_LIMIT: strongest negative lobe RCAS allows


# ---------------------------------------------------------------------------------------------
# Shared helpers


def _check(image: np.ndarray, height: int, width: int, channels3: bool = False) -> np.ndarray:
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 3 or img.shape[0] < 1 or img.shape[1] < 1:
        raise ValueError(f"image must be (h, w, C), got shape {img.shape}")
    if channels3 and img.shape[2] != 3:
        raise ValueError(f"image must be (h, w, 3), got shape {img.shape}")
    if int(height) < 1 or int(width) < 1:
        raise ValueError(f"target size must be positive, got {(height, width)}")
    return img


def _centres(n_in: int, n_out: int) -> np.ndarray:
    """Input-pixel coordinate of each output pixel centre: (x + 0.5) * n_in / n_out - 0.5."""
    return (np.arange(n_out, dtype=np.float64) + 0.5) * (n_in / n_out) - 0.5


def _separable(img: np.ndarray, height: int, width: int, taps) -> np.ndarray:
    """Apply a separable filter: `taps(n_in, n_out)` gives a list of (index, weight) pairs, each
    an (n_out,) array, indices already clamped to the edge."""
    h, w = img.shape[:2]
    rows = taps(h, height)
    tmp = sum(wt[:, None, None] * img[idx] for idx, wt in rows)  # (height, w, C)
    cols = taps(w, width)
    out = sum(wt[None, :, None] * tmp[:, idx] for idx, wt in cols)  # (height, width, C)
    return np.clip(out, 0.0, 1.0)


# ---------------------------------------------------------------------------------------------
# Bilinear and bicubic


def _bilinear_taps(n_in: int, n_out: int):
    p = _centres(n_in, n_out)
    f = np.floor(p)
    t = p - f
    f = f.astype(np.int64)
    return [(np.clip(f, 0, n_in - 1), 1.0 - t), (np.clip(f + 1, 0, n_in - 1), t)]


def _keys(x: np.ndarray, a: float = KEYS_A) -> np.ndarray:
    """Keys cubic convolution kernel."""
    x = np.abs(x)
    near = ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
    far = ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a
    return np.where(x <= 1.0, near, np.where(x < 2.0, far, 0.0))


def _bicubic_taps(n_in: int, n_out: int):
    p = _centres(n_in, n_out)
    f = np.floor(p)
    t = p - f
    f = f.astype(np.int64)
    return [(np.clip(f + k, 0, n_in - 1), _keys(t - k)) for k in (-1, 0, 1, 2)]


def bilinear(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Bilinear upscale (GPU texture geometry, clamp-to-edge) to (height, width)."""
    img = _check(image, height, width)
    return _separable(img, int(height), int(width), _bilinear_taps)


def bicubic(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Keys cubic-convolution (a = -0.5, i.e. Catmull-Rom) upscale, GPU texture geometry,
    clamp-to-edge, separable; output clipped to [0, 1]."""
    img = _check(image, height, width)
    return _separable(img, int(height), int(width), _bicubic_taps)


# ---------------------------------------------------------------------------------------------
# ffx_a.h approximations (emulated on float32 bit patterns, as the shader computes them)


def _bits_f32(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


def _f32(bits: np.ndarray) -> np.ndarray:
    return bits.astype(np.uint32).view(np.float32).astype(np.float64)


def _prx_lo_rcp(a: np.ndarray, approx: bool) -> np.ndarray:
    """APrxLoRcpF1: 1/a from 0x7ef07ebb - bits(a). Finite (about 1.6e38) at a = 0."""
    if approx:
        return _f32(np.uint32(0x7EF07EBB) - _bits_f32(a))
    with np.errstate(divide="ignore"):
        return np.where(a > 0, 1.0 / np.maximum(a, 1e-300), 1.6e38)


def _prx_lo_rsq(a: np.ndarray, approx: bool) -> np.ndarray:
    """APrxLoRsqF1: 1/sqrt(a) from 0x5f347d74 - (bits(a) >> 1)."""
    if approx:
        return _f32(np.uint32(0x5F347D74) - (_bits_f32(a) >> np.uint32(1)))
    return 1.0 / np.sqrt(np.maximum(a, 1e-300))


def _prx_med_rcp(a: np.ndarray, approx: bool) -> np.ndarray:
    """APrxMedRcpF1: the low-precision guess 0x7ef19fff - bits(a) and one Newton step."""
    if approx:
        b = _f32(np.uint32(0x7EF19FFF) - _bits_f32(a))
        return b * (-b * a + 2.0)
    with np.errstate(divide="ignore"):
        return np.where(a != 0, 1.0 / np.where(a != 0, a, 1.0), 1.6e38)


def _luma2(img: np.ndarray) -> np.ndarray:
    """FSR's 'luma times 2' in two FMAs: B*0.5 + (R*0.5 + G)."""
    return img[..., 2] * 0.5 + (img[..., 0] * 0.5 + img[..., 1])


# ---------------------------------------------------------------------------------------------
# EASU

#   12-tap pattern around the 2x2 quad f g / j k, as (dx, dy) from f (FSR's 'fp'):
#        b c
#      e f g h
#      i j k l
#        n o
_EASU_TAPS = {
    "b": (0, -1), "c": (1, -1),
    "e": (-1, 0), "f": (0, 0), "g": (1, 0), "h": (2, 0),
    "i": (-1, 1), "j": (0, 1), "k": (1, 1), "l": (2, 1),
    "n": (0, 2), "o": (1, 2),
}
# FsrEasuF's accumulation order (floating-point sums are order dependent; keep the shader's).
_EASU_ORDER = ("b", "c", "i", "j", "f", "e", "k", "l", "h", "g", "o", "n")


def _easu_set(dirx, diry, length, w, lA, lB, lC, lD, lE, approx: bool):
    """FsrEasuSetF for one quad pixel, vectorised. Cross neighbourhood
         a
       b c d
         e
    dir is the central difference (d - b, e - a), weighted bilinearly; the length term is
    |d - b| / max(|d - c|, |c - b|), saturated and squared, which is 0 at a gradient reversal
    (a thin line or noise) and 1 on a monotone edge, summed over x and y."""
    dir_x, len_x = _easu_axis(lB, lC, lD, approx)
    dir_y, len_y = _easu_axis(lA, lC, lE, approx)
    dirx += dir_x * w
    diry += dir_y * w
    length += (len_x * len_x + len_y * len_y) * w


def _easu_axis(before, centre, after, approx: bool):
    """One axis of FsrEasuSetF: the central difference, and its length term before squaring."""
    span = _prx_lo_rcp(np.maximum(np.abs(after - centre), np.abs(centre - before)), approx)
    direction = after - before
    return direction, np.clip(np.abs(direction) * span, 0.0, 1.0)


def easu(image: np.ndarray, height: int, width: int, *, approx: bool = True) -> np.ndarray:
    """FSR 1 EASU (Edge-Adaptive Spatial Upsampling) of an sRGB-encoded image to (height, width).

    Re-implementation of ``FsrEasuF`` (ffx_fsr1.h, AMD FidelityFX Super Resolution 1.0, MIT
    licence, Advanced Micro Devices, Inc.): a 12-tap, direction- and anisotropy-adaptive
    approximation of a lanczos2 kernel, de-rung by clamping to the min/max of the 4 nearest input
    pixels. Taps outside the image clamp to the edge (a clamp sampler). ``approx`` reproduces the
    shader's bit-trick reciprocal / rsqrt approximations (default) or uses exact ones.
    AMD designs EASU for 1x to 4x area scaling (up to 2x per axis); it runs at any ratio.
    """
    img = _check(image, height, width, channels3=True)
    height, width = int(height), int(width)
    h, w = img.shape[:2]
    luma = _luma2(img)

    # FsrEasuCon / FsrEasuF: pp = ip * (in/out) + (0.5 * in/out - 0.5); fp = floor(pp); pp -= fp.
    px = _centres(w, width)
    py = _centres(h, height)
    fx = np.floor(px)
    fy = np.floor(py)
    ppx = (px - fx)[None, :]  # (1, W)
    ppy = (py - fy)[:, None]  # (H, 1)
    fx = fx.astype(np.int64)
    fy = fy.astype(np.int64)
    cols = {d: np.clip(fx + d, 0, w - 1)[None, :] for d in (-1, 0, 1, 2)}
    rows = {d: np.clip(fy + d, 0, h - 1)[:, None] for d in (-1, 0, 1, 2)}

    L = {}
    C = {}
    for name, (dx, dy) in _EASU_TAPS.items():
        r, c = rows[dy], cols[dx]
        L[name] = luma[r, c]  # (H, W)
        C[name] = img[r, c]  # (H, W, 3)

    # Direction and length, bilinearly accumulated over the quad  s t / u v  =  f g / j k.
    shape = (height, width)
    dirx = np.zeros(shape)
    diry = np.zeros(shape)
    length = np.zeros(shape)
    one_x, one_y = 1.0 - ppx, 1.0 - ppy
    _easu_set(dirx, diry, length, one_x * one_y, L["b"], L["e"], L["f"], L["g"], L["j"], approx)  # s = f
    _easu_set(dirx, diry, length, ppx * one_y, L["c"], L["f"], L["g"], L["h"], L["k"], approx)  # t = g
    _easu_set(dirx, diry, length, one_x * ppy, L["f"], L["i"], L["j"], L["k"], L["n"], approx)  # u = j
    _easu_set(dirx, diry, length, ppx * ppy, L["g"], L["j"], L["k"], L["l"], L["o"], approx)  # v = k

    # Normalise the direction (approximate rsqrt), with cleanup close to zero: no direction
    # becomes the x axis.
    dir_r = dirx * dirx + diry * diry
    zro = dir_r < 1.0 / 32768.0
    dir_r = np.where(zro, 1.0, _prx_lo_rsq(dir_r, approx))
    dirx = np.where(zro, 1.0, dirx) * dir_r
    diry = diry * dir_r
    # len from {0 to 2} to {0 to 1}, shaped with a square.
    length = length * 0.5
    length = length * length
    # Stretch {1 on horizontal/vertical, sqrt(2) on the diagonal}.
    stretch = (dirx * dirx + diry * diry) * _prx_lo_rcp(np.maximum(np.abs(dirx), np.abs(diry)), approx)
    # Anisotropic length after rotation: x from 1 to 'stretch', y from 1 to 0.5 on edges.
    len2x = 1.0 + (stretch - 1.0) * length
    len2y = 1.0 + (-0.5) * length
    # Negative-lobe strength: the window moves from +/-sqrt(2) to slightly beyond 2 on edges.
    lob = 0.5 + ((1.0 / 4.0 - 0.04) - 0.5) * length
    # distance^2 clipping point at the end of the adjustable window.
    clp = _prx_lo_rcp(lob, approx)

    # De-ringing bounds: min/max of the 4 nearest (f g j k).
    min4 = np.minimum(np.minimum(C["f"], np.minimum(C["g"], C["j"])), C["k"])
    max4 = np.maximum(np.maximum(C["f"], np.maximum(C["g"], C["j"])), C["k"])

    # FsrEasuTapF for each of the 12 taps.
    acc = np.zeros(shape + (3,))
    acc_w = np.zeros(shape)
    for name in _EASU_ORDER:
        dx, dy = _EASU_TAPS[name]
        offx = dx - ppx
        offy = dy - ppy
        # Rotate the offset by the direction, then apply the anisotropy.
        vx = (offx * dirx + offy * diry) * len2x
        vy = (offx * (-diry) + offy * dirx) * len2y
        d2 = np.minimum(vx * vx + vy * vy, clp)  # limit to the window
        # Lanczos2 approximation without sin/rcp/sqrt:
        #   (25/16 * (2/5 * x^2 - 1)^2 - (25/16 - 1)) * (lob * x^2 - 1)^2
        #    |______________ base _______________|     |__ window ___|
        wb = (2.0 / 5.0) * d2 - 1.0
        wa = lob * d2 - 1.0
        wb = wb * wb
        wa = wa * wa
        wb = (25.0 / 16.0) * wb - (25.0 / 16.0 - 1.0)
        wt = wb * wa
        acc += C[name] * wt[..., None]
        acc_w += wt

    # Normalise (ARcpF1 is a full-precision reciprocal) and de-ring.
    pix = np.minimum(max4, np.maximum(min4, acc * (1.0 / acc_w)[..., None]))
    return np.clip(pix, 0.0, 1.0)


# ---------------------------------------------------------------------------------------------
# RCAS


def rcas(image: np.ndarray, sharpness: float = 0.2, *, denoise: bool = False, approx: bool = True) -> np.ndarray:
    """FSR 1 RCAS (Robust Contrast Adaptive Sharpening) of an (H, W, 3) image in [0, 1].

    Re-implementation of ``FsrRcasF`` (ffx_fsr1.h, AMD FidelityFX Super Resolution 1.0, MIT
    licence, Advanced Micro Devices, Inc.). ``sharpness`` follows ``FsrRcasCon``: stops of
    attenuation, 0.0 is the strongest sharpening and each +1.0 halves it. ``denoise`` enables
    the optional FSR_RCAS_DENOISE path. Pixels off the image clamp to the edge."""
    img = _check(image, 1, 1, channels3=True)
    con = float(np.exp2(-float(sharpness)))
    pad = np.pad(img, ((1, 1), (1, 1), (0, 0)), mode="edge")
    #    b
    #  d e f
    #    h
    b = pad[:-2, 1:-1]
    d = pad[1:-1, :-2]
    e = img
    f = pad[1:-1, 2:]
    hh = pad[2:, 1:-1]

    mn4 = np.minimum(np.minimum(b, np.minimum(d, f)), hh)
    mx4 = np.maximum(np.maximum(b, np.maximum(d, f)), hh)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Limiters (full-precision reciprocals): the lobe weight at which the 5-tap result would
        # leave [0, 1]. 0/0 cases give NaN, which the GPU's min/max discard; fmax/fmin do too.
        hit_min = mn4 * (1.0 / (4.0 * mx4))
        hit_max = (1.0 - mx4) * (1.0 / (4.0 * mn4 - 4.0))
        lobe_rgb = np.fmax(-hit_min, hit_max)
    lobe = np.fmax(np.fmax(lobe_rgb[..., 0], lobe_rgb[..., 1]), lobe_rgb[..., 2])
    lobe = np.fmax(-RCAS_LIMIT, np.fmin(lobe, 0.0)) * con

    if denoise:
        bL, dL, eL, fL, hL = (_luma2(x) for x in (b, d, e, f, hh))
        nz = 0.25 * bL + 0.25 * dL + 0.25 * fL + 0.25 * hL - eL
        rng = np.maximum(np.maximum(np.maximum(bL, dL), np.maximum(eL, fL)), hL) - np.minimum(
            np.minimum(np.minimum(bL, dL), np.minimum(eL, fL)), hL)
        nz = np.clip(np.abs(nz) * _prx_med_rcp(rng, approx), 0.0, 1.0)
        lobe = lobe * (-0.5 * nz + 1.0)

    # Resolve with the medium-precision reciprocal, as the shader does.
    rcp_l = _prx_med_rcp(4.0 * lobe + 1.0, approx)[..., None]
    lobe = lobe[..., None]
    pix = (lobe * b + lobe * d + lobe * hh + lobe * f + e) * rcp_l
    return np.clip(pix, 0.0, 1.0)


def fsr1(image: np.ndarray, height: int, width: int, sharpness: float = 0.2, *, approx: bool = True) -> np.ndarray:
    """The full FSR 1 chain: EASU to (height, width), then RCAS (``sharpness`` in stops, see
    :func:`rcas`)."""
    return rcas(easu(image, height, width, approx=approx), sharpness, approx=approx)
