"""NumPy twin of the client's texture footprint taps (web/shaders/footprint.glsl): albedo and
emission integrated over each pixel's footprint, as the reference path tracer's box filter
integrates them, and the exact box average of a bilinear texture that the taps approximate.

A pixel's footprint in UV is the parallelogram uv ± ½·dFdx(uv) ± ½·dFdy(uv). The shader spreads
nx × ny taps over it (per screen axis one per `texture_texels_per_tap` texels of its length, at
most `texture_taps`), each a trilinear lookup at the mip level of its share of the footprint plus
`texture_lod_bias` (trilinear's kernel spans about twice its level's texel, so −1 makes the taps'
kernels tile the pixel instead of overlapping), and averages them. Irradiance is smooth over a
pixel and texture is not, so `emissive + E · mean(albedo)` is what the reference integrates.

Textures here are as the GPU holds a glTF colour texture: sRGB bytes decoded to linear before
filtering, each mip level the 2×2 box average of the one above in linear light, stored again as
sRGB bytes. Rows run with v (row 0 is v = 0), as glTF, three.js (flipY = false) and Mitsuba agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srssis import conventions
from srssis.stream.display import srgb8


def taps_defaults() -> tuple[int, float, float]:
    """(texture_taps, texture_texels_per_tap, texture_lod_bias) of shared/constants.json "superres"."""
    c = conventions.constants()["superres"]
    return int(c["texture_taps"]), float(c["texture_texels_per_tap"]), float(c["texture_lod_bias"])


def srgb_decode(data: np.ndarray) -> np.ndarray:
    """sRGB bytes → linear float64."""
    c = np.asarray(data, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@dataclass
class MipTexture:
    """A texture's mip chain in linear RGB (level 0 first, each (h, w, 3) float64) and its wrap."""

    levels: list[np.ndarray]
    wrap: str = "repeat"  # "repeat", "clamp" or "mirror"

    @classmethod
    def from_srgb(cls, image: np.ndarray, wrap: str = "repeat", mipmapped: bool = True) -> "MipTexture":
        """The chain WebGL's generateMipmap makes of an SRGB8 texture (level 0: the bytes as they are)."""
        levels = [srgb_decode(np.asarray(image)[..., :3])]
        while mipmapped and max(levels[-1].shape[:2]) > 1:
            above = levels[-1]
            above = np.repeat(above, 2, axis=0) if above.shape[0] == 1 else above
            above = np.repeat(above, 2, axis=1) if above.shape[1] == 1 else above
            h, w = above.shape[0] // 2, above.shape[1] // 2
            a = above[: 2 * h, : 2 * w]
            box = (a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2]) / 4
            levels.append(srgb_decode(srgb8(box)))
        return cls(levels, wrap)

    @property
    def size(self) -> tuple[int, int]:
        return self.levels[0].shape[1], self.levels[0].shape[0]


def _wrap(i: np.ndarray, n: int, mode: str) -> np.ndarray:
    if mode == "clamp":
        return np.clip(i, 0, n - 1)
    if mode == "mirror":
        period = np.mod(i, 2 * n)
        return np.where(period < n, period, 2 * n - 1 - period)
    return np.mod(i, n)


def bilinear(level: np.ndarray, uv: np.ndarray, wrap: str = "repeat") -> np.ndarray:
    """GL's LINEAR lookup of one level at uv (N, 2): (N, 3)."""
    h, w = level.shape[:2]
    x, y = uv[:, 0] * w - 0.5, uv[:, 1] * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    a, b = (x - x0)[:, None], (y - y0)[:, None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    xi, xj = _wrap(x0, w, wrap), _wrap(x0 + 1, w, wrap)
    yi, yj = _wrap(y0, h, wrap), _wrap(y0 + 1, h, wrap)
    return ((1 - b) * ((1 - a) * level[yi, xi] + a * level[yi, xj])
            + b * ((1 - a) * level[yj, xi] + a * level[yj, xj]))


def trilinear(tex: MipTexture, uv: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """GL's textureLod with LINEAR_MIPMAP_LINEAR / LINEAR at level `lod` (N,): (N, 3). A level
    at or below 0 magnifies (level 0, bilinear); past the last level, the last."""
    lod = np.asarray(lod, np.float64)
    top = len(tex.levels) - 1
    out = np.zeros((len(uv), 3))
    mag = lod <= 0
    if mag.any():
        out[mag] = bilinear(tex.levels[0], uv[mag], tex.wrap)
    lam = np.clip(lod, 0.0, top)
    d1 = np.floor(lam).astype(np.int64)
    for d in np.unique(d1[~mag]):
        sel = ~mag & (d1 == d)
        f = (lam[sel] - d)[:, None]
        lower = bilinear(tex.levels[d], uv[sel], tex.wrap)
        out[sel] = lower if d >= top else (1 - f) * lower + f * bilinear(tex.levels[d + 1], uv[sel], tex.wrap)
    return out


def tap_counts(texels: np.ndarray, taps: int, texels_per_tap: float) -> np.ndarray:
    """Taps along one screen axis for a footprint `texels` long there."""
    return np.clip(np.ceil(np.asarray(texels, np.float64) / texels_per_tap), 1, max(1, taps)).astype(np.int64)


def footprint_mean(tex: MipTexture, uv: np.ndarray, dx: np.ndarray, dy: np.ndarray, taps: int | None = None,
                   texels_per_tap: float | None = None, lod_bias: float | None = None) -> np.ndarray:
    """footprintMean of footprint.glsl for N pixels: uv, dFdx(uv), dFdy(uv) each (N, 2) → (N, 3).
    With taps ≤ 1 it is one isotropic trilinear lookup at the whole footprint's level (the shader's
    single tap is the hardware's anisotropic filter, which this does not model)."""
    default = taps_defaults()
    taps, texels_per_tap, lod_bias = (default[k] if v is None else v for k, v in enumerate((taps, texels_per_tap, lod_bias)))
    uv, dx, dy = (np.asarray(a, np.float64).reshape(-1, 2) for a in (uv, dx, dy))
    size = np.asarray(tex.size, np.float64)
    if taps <= 1:
        rho = np.maximum(np.linalg.norm(dx * size, axis=1), np.linalg.norm(dy * size, axis=1))
        return trilinear(tex, uv, np.log2(np.maximum(rho, 1e-6)))
    nx = tap_counts(np.linalg.norm(dx * size, axis=1), taps, texels_per_tap)
    ny = tap_counts(np.linalg.norm(dy * size, axis=1), taps, texels_per_tap)
    tdx, tdy = dx / nx[:, None], dy / ny[:, None]
    rho = np.maximum(np.linalg.norm(tdx * size, axis=1), np.linalg.norm(tdy * size, axis=1))
    lod = np.log2(np.maximum(rho, 1e-6)) + lod_bias
    first = uv - 0.5 * (dx + dy) + 0.5 * (tdx + tdy)
    total = np.zeros((len(uv), 3))
    for j in range(int(ny.max(initial=1))):
        for i in range(int(nx.max(initial=1))):
            sel = (i < nx) & (j < ny)
            total[sel] += trilinear(tex, first[sel] + i * tdx[sel] + j * tdy[sel], lod[sel])
    return total / (nx * ny)[:, None]


@dataclass
class MaterialMaps:
    """What the forward pass knows of one material: linear factors and optional textures."""

    base_color: np.ndarray  # (3,)
    map: MipTexture | None = None
    emissive: np.ndarray | None = None  # (3,), emissive factor × strength
    emissive_map: MipTexture | None = None


def surface_buffers(uv_index: np.ndarray, derivatives: np.ndarray, covered: np.ndarray, materials: list[MaterialMaps],
                    taps: int | None = None, texels_per_tap: float | None = None,
                    lod_bias: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Albedo and emission (each (H, W, 3)) from the forward pass's uv output ((u, v, material
    index, 1) per pixel) and its uv_derivatives output ((dFdx(uv), dFdy(uv))); 0 where not covered."""
    h, w = covered.shape
    uv, index = uv_index[..., :2].reshape(-1, 2), np.rint(uv_index[..., 2]).astype(np.int64).ravel()
    dx, dy = derivatives[..., :2].reshape(-1, 2), derivatives[..., 2:4].reshape(-1, 2)
    albedo, emissive = np.zeros((h * w, 3)), np.zeros((h * w, 3))
    cov = covered.ravel()
    for k, m in enumerate(materials):
        sel = cov & (index == k)
        if not sel.any():
            continue
        albedo[sel] = np.asarray(m.base_color, np.float64)
        if m.map is not None:
            albedo[sel] *= footprint_mean(m.map, uv[sel], dx[sel], dy[sel], taps, texels_per_tap, lod_bias)
        emissive[sel] = np.zeros(3) if m.emissive is None else np.asarray(m.emissive, np.float64)
        if m.emissive_map is not None:
            emissive[sel] *= footprint_mean(m.emissive_map, uv[sel], dx[sel], dy[sel], taps, texels_per_tap, lod_bias)
    return albedo.reshape(h, w, 3), emissive.reshape(h, w, 3)


def _hat_integral(s: np.ndarray) -> np.ndarray:
    """∫_{−∞}^{s} of the unit hat max(0, 1 − |t|)."""
    s = np.clip(s, -1.0, 1.0)
    return np.where(s < 0, 0.5 * (s + 1) ** 2, 1 - 0.5 * (1 - s) ** 2)


def _axis_weights(lo: np.ndarray, hi: np.ndarray, n: int, wrap: str) -> tuple[np.ndarray, np.ndarray]:
    """Texel indices (N, K) and the integral of each one's hat over [lo, hi] (texel units, N,)."""
    first = np.floor(lo - 0.5).astype(np.int64) - 1
    k = np.arange(int(np.max(np.ceil(hi - lo), initial=0)) + 4)
    idx = first[:, None] + k[None]
    weights = _hat_integral(hi[:, None] - (idx + 0.5)) - _hat_integral(lo[:, None] - (idx + 0.5))
    return _wrap(idx, n, wrap), weights


def box_average(level: np.ndarray, u0, u1, v0, v1, wrap: str = "repeat") -> np.ndarray:
    """The exact mean of the bilinear reconstruction of `level` (h, w, 3) over the UV rectangles
    [u0, u1] × [v0, v1] (each (N,)), what a box filter integrates: (N, 3). Bilinear is separable,
    so the mean is Σ texel · (∫ hat along u) · (∫ hat along v) / area."""
    h, w = level.shape[:2]
    u0, u1, v0, v1 = (np.asarray(a, np.float64).ravel() for a in (u0, u1, v0, v1))
    xi, wx = _axis_weights(u0 * w, u1 * w, w, wrap)
    yi, wy = _axis_weights(v0 * h, v1 * h, h, wrap)
    total = np.zeros((len(u0), 3))
    for b in range(yi.shape[1]):
        rows = level[yi[:, b]]  # (N, w, 3)
        along = np.take_along_axis(rows, xi[:, :, None], axis=1)  # (N, K, 3)
        total += wy[:, b, None] * (wx[:, :, None] * along).sum(1)
    area = (u1 - u0) * w * (v1 - v0) * h
    return total / area[:, None]
