"""NumPy twin of the MSAA pass over colours shaded at the pixel centres (web/shaders/centres.glsl,
SuperResolutionPass `centres`).

The scene is shaded once per pixel at its centre, without MSAA, which also records the surface it
saw there: uv, material (index + 1) and normal (surface_key) and inverse view depth. Each fragment of the MSAA pass then takes
the colour of the centre that saw its surface: its own pixel's when that centre's miss is at most 1,
else the 3×3 neighbour with the smallest miss at most 1 (on a tie the first in NEIGHBOURS: edge-
adjacent before diagonal). A centre's miss is infinite for nothing, another material or a normal whose dot product
with the fragment's is below `centre_normal_cos`, else the
larger of its inverse depth's distance from what the fragment's plane predicts there, in units of
`centre_depth_tolerance` × the fragment's inverse depth + `centre_slope_tolerance` × its change
over one pixel (x + y), and its uv's distance (per axis) from the plane's prediction, in units of
`centre_uv_tolerance` × the uv's change over one pixel (the larger axis). A fragment no centre saw
takes its own centre's colour: HIDDEN when it lies behind that centre's surface by more than the
depth tolerance, else SHADE (geometry thinner than a pixel, an atlas's seam: what only shading it
again would get right, which the shader does not do; centres.glsl says why). Inverse depth is affine in screen space over a plane, so the plane's prediction is exact there.

Images are at pixel centres, rows bottom-up as WebGL reads them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srssis import conventions
from srssis.twin.superres import oct_decode, oct_encode

OWN, NEIGHBOUR, HIDDEN, SHADE = 0, 1, 2, 3
NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, 1), (1, -1), (-1, -1))  # (x, y), the search's order


@dataclass
class Fragments:
    """One fragment per pixel, what it knows at the pixel's centre; arrays (h, w) or (h, w, 2)."""

    inverse: np.ndarray  # 1 / view depth
    dinv: np.ndarray  # its change per pixel, (x, y)
    uv: np.ndarray
    duv_dx: np.ndarray
    duv_dy: np.ndarray
    ids: np.ndarray  # material index + 1
    normal: np.ndarray  # (h, w, 3), facing the camera


def tolerances() -> tuple[float, float, float, float]:
    """(centre_depth_tolerance, centre_slope_tolerance, centre_uv_tolerance, centre_normal_cos) of
    shared/constants.json "superres"."""
    c = conventions.constants()["superres"]
    return tuple(float(c[k]) for k in ("centre_depth_tolerance", "centre_slope_tolerance", "centre_uv_tolerance", "centre_normal_cos"))


def surface_key(ids: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The material (index + 1, mod 256) and the octahedral normal in 8 bits per axis, as one
    integer below 2^24 (centres.glsl surfaceKey)."""
    q = np.floor((oct_encode(normal) * 0.5 + 0.5) * 255.0 + 0.5)
    return np.mod(ids, 256) * 65536.0 + q[..., 0] * 256.0 + q[..., 1]


def _key_agrees(key: np.ndarray, ids: np.ndarray, normal: np.ndarray, cos: float) -> np.ndarray:
    material, rest = np.floor(key / 65536.0), np.mod(key, 65536.0)
    seen = oct_decode(np.stack([np.floor(rest / 256.0), np.mod(rest, 256.0)], -1) / 255.0 * 2.0 - 1.0)
    return (material == np.mod(ids, 256)) & ((seen * normal).sum(-1) >= cos)


def _misses(f: Fragments, padded: np.ndarray, i: int, j: int, depth_tol: np.ndarray, uv_tol: np.ndarray,
            cos: float) -> tuple[np.ndarray, np.ndarray]:
    """For each fragment's centre offset by (i, j) (rows bottom-up: +j is up) in the centres padded by
    one pixel of nothing (centres.glsl centreMisses): its miss, and its inverse-depth distance from the
    fragment's plane whatever its material; both infinite where nothing was drawn."""
    h, w = f.inverse.shape
    s = padded[1 + j:1 + j + h, 1 + i:1 + i + w]
    drawn = s[..., 3] > 0
    depth = np.abs(s[..., 3] - (f.inverse + i * f.dinv[..., 0] + j * f.dinv[..., 1]))
    uv = np.abs(s[..., :2] - (f.uv + i * f.duv_dx + j * f.duv_dy)).max(-1) / uv_tol
    agrees = drawn & _key_agrees(s[..., 2], f.ids, f.normal, cos)
    return np.where(agrees, np.maximum(depth / depth_tol, uv), np.inf), np.where(drawn, depth, np.inf)


def resolve(f: Fragments, surface: np.ndarray, tolerance: tuple[float, float, float, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the fragments over the centres' surface (h, w, 4: u, v, surface_key, inverse depth; 0
    where nothing was drawn): the offset (h, w, 2) of the chosen centre in pixels, (x, y); how
    (h, w): OWN, NEIGHBOUR, HIDDEN or SHADE; and the offset of the centre whose irradiance lights the
    fragment: the chosen one, or where no centre saw it (HIDDEN, SHADE), the centre nearest its
    plane in inverse depth whatever its material (its own first, then NEIGHBOURS' order, on a tie)."""
    depth_k, slope_k, uv_k, cos = tolerance or tolerances()
    depth_tol = depth_k * f.inverse + slope_k * np.abs(f.dinv).sum(-1)
    uv_tol = uv_k * np.maximum(np.abs(f.duv_dx), np.abs(f.duv_dy)).max(-1) + 1e-7
    h, w = f.inverse.shape
    padded = np.pad(np.asarray(surface, np.float64), ((1, 1), (1, 1), (0, 0)))
    offset = np.zeros((h, w, 2), np.int32)
    best = np.ones((h, w))
    found = np.zeros((h, w), bool)
    light = np.zeros((h, w, 2), np.int32)
    own_miss, nearest = _misses(f, padded, 0, 0, depth_tol, uv_tol, cos)
    for i, j in NEIGHBOURS:
        miss, depth = _misses(f, padded, i, j, depth_tol, uv_tol, cos)
        better = np.where(found, miss < best, miss <= best)
        best = np.where(better, miss, best)
        offset[better] = (i, j)
        found |= better
        closer = depth < nearest
        nearest = np.where(closer, depth, nearest)
        light[closer] = (i, j)
    how = np.full((h, w), SHADE, np.int32)
    how[found] = NEIGHBOUR
    own = np.asarray(surface, np.float64)
    how[~found & (own[..., 3] > 0) & (f.inverse < own[..., 3] - depth_tol)] = HIDDEN
    is_own = own_miss <= 1
    how[is_own] = OWN
    offset[is_own] = 0
    seen = found | is_own
    light[seen] = offset[seen]
    return offset, how, light
