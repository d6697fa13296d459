"""NumPy twin of the client's super-resolution (web/shaders/superres.frag.glsl): the same maths,
step for step, for tests and the bench.

Conventions (as WebGL holds them): every image here is row 0 at the *bottom*; sample texel (x, y)
has its centre at (x + 0.5, y + 0.5) in window coordinates. Mitsuba images (row 0 at the top) are
flipped with `np.flipud` before they come here.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from srssis import conventions
from srssis.camera import Camera, projection_matrix

NONE, INNER, OUTER = 0, 1, 2  # which filter produced a pixel's irradiance


def _defaults() -> dict:
    return {k: v for k, v in conventions.constants()["superres"].items() if not k.startswith("_")}


@dataclass
class Params:
    sigma: float = field(default_factory=lambda: _defaults()["sigma"])
    normal_power: float = field(default_factory=lambda: _defaults()["normal_power"])
    normal_floor: float = field(default_factory=lambda: _defaults()["normal_floor"])
    depth_base: float = field(default_factory=lambda: _defaults()["depth_base"])
    depth_slope: float = field(default_factory=lambda: _defaults()["depth_slope"])
    outer: bool = field(default_factory=lambda: _defaults()["outer"])
    outer_distance_px: float = field(default_factory=lambda: _defaults()["outer_distance_px"])
    outer_weight: float = field(default_factory=lambda: _defaults()["outer_weight"])
    interpolate: bool = field(default_factory=lambda: _defaults()["interpolate"])
    conditional: bool = field(default_factory=lambda: _defaults()["conditional"])
    ring_bound_margin: float = field(default_factory=lambda: _defaults()["ring_bound_margin"])
    no_weight_epsilon: float = field(default_factory=lambda: _defaults()["no_weight_epsilon"])
    # the albedo's footprint taps (srssis.twin.footprint)
    texture_taps: int = field(default_factory=lambda: _defaults()["texture_taps"])
    texture_texels_per_tap: float = field(default_factory=lambda: _defaults()["texture_texels_per_tap"])
    texture_lod_bias: float = field(default_factory=lambda: _defaults()["texture_lod_bias"])

    @classmethod
    def from_dict(cls, d: dict) -> "Params":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})


@dataclass
class SampleFrame:
    """One decoded sample as the client holds it."""

    camera: Camera  # aspect = width / height
    irradiance: np.ndarray  # (h, w, 3) decoded, bottom-up
    gbuffer: np.ndarray  # (h, w, 4): world normal xyz, view depth (0 = no geometry), bottom-up
    mean_irradiance: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def size(self) -> tuple[int, int]:
        return self.irradiance.shape[1], self.irradiance.shape[0]


@dataclass
class ViewBuffers:
    """Per display pixel, at the pixel centre: what the forward pass rasterizes (bottom-up)."""

    position: np.ndarray  # (H, W, 3) world
    normal: np.ndarray  # (H, W, 3) world, unit, facing the viewer
    albedo: np.ndarray  # (H, W, 3) linear base colour × texture over the pixel (srssis.twin.footprint)
    emissive: np.ndarray  # (H, W, 3) linear
    covered: np.ndarray  # (H, W) bool: geometry under the pixel centre


def _sign_not_zero(v):
    return np.where(v >= 0, 1.0, -1.0)


def oct_encode(n: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) -> octahedral (..., 2) in [-1, 1] (web/shaders/packing.glsl)."""
    n = np.asarray(n, np.float64)
    p = n[..., :2] / np.maximum(np.abs(n).sum(-1, keepdims=True), 1e-30)
    folded = (1.0 - np.abs(p[..., ::-1])) * _sign_not_zero(p)
    return np.where(n[..., 2:3] >= 0, p, folded)


def oct_decode(e: np.ndarray) -> np.ndarray:
    e = np.asarray(e, np.float64)
    z = 1.0 - np.abs(e[..., 0]) - np.abs(e[..., 1])
    xy = np.where((z < 0)[..., None], (1.0 - np.abs(e[..., ::-1])) * _sign_not_zero(e), e)
    v = np.concatenate([xy, z[..., None]], -1)
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-30)


def pack_sample(sample: SampleFrame) -> SampleFrame:
    """The sample as the SR pass reads it (web/shaders/sample_pack.frag.glsl): depth as is (float32),
    the normal through octahedral 2 x 16-bit unorm, the irradiance through half floats."""
    g = sample.gbuffer.astype(np.float64)
    unorm = np.rint(np.clip(oct_encode(g[..., :3]) * 0.5 + 0.5, 0.0, 1.0) * 65535.0)
    normal = oct_decode(unorm / 65535.0 * 2.0 - 1.0)
    gbuffer = np.concatenate([normal, sample.gbuffer[..., 3:4].astype(np.float64)], -1)
    irradiance = np.asarray(sample.irradiance).astype(np.float16).astype(np.float64)
    return SampleFrame(camera=sample.camera, irradiance=irradiance, gbuffer=gbuffer, mean_irradiance=sample.mean_irradiance)


def inner_offsets() -> np.ndarray:
    return np.array([(dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1)])


def outer_offsets(scale: float, params: Params) -> np.ndarray:
    """Two sparse diamonds (Manhattan distance R and R/2 texels, 8 taps each)."""
    reach = max(4, int(round(params.outer_distance_px / scale)))  # round half to even, as GLSL roundEven
    taps = []
    for r in (reach, reach // 2):
        h = max(1, r // 2)
        taps += [(r, 0), (-r, 0), (0, r), (0, -r), (h, r - h), (-h, r - h), (h, -(r - h)), (-h, -(r - h))]
    return np.array(taps)


def window_gaussian(t: np.ndarray, sigma: float) -> np.ndarray:
    return np.maximum(np.exp(-t * t / (2 * sigma * sigma)) - np.exp(-2.25 / (2 * sigma * sigma)), 0.0)


def into_sample(cam: Camera, size, position):
    """Texel coordinates u (N, 2), view depth d_p (N,), unit vector toward the camera (N, 3), and
    whether each point lies inside the sample's frustum."""
    w, h = size
    view = np.linalg.inv(cam.matrix)
    ph = np.concatenate([position, np.ones((len(position), 1))], axis=1)
    clip = ph @ (projection_matrix(cam, w, h) @ view).T
    inside = clip[:, 3] > 1e-6
    ndc = clip[:, :3] / np.where(inside, clip[:, 3], 1.0)[:, None]
    inside &= (np.abs(ndc[:, 0]) <= 1) & (np.abs(ndc[:, 1]) <= 1)
    u = np.stack([(ndc[:, 0] * 0.5 + 0.5) * w, (ndc[:, 1] * 0.5 + 0.5) * h], axis=1)
    depth = -(ph @ view.T)[:, 2]
    toward = cam.position - position
    toward /= np.maximum(np.linalg.norm(toward, axis=1, keepdims=True), 1e-12)
    return u, depth, toward, inside


def depth_scale(cos_view, params: Params):
    """eq. 8's 1 / (depth_base + depth_slope * angle): once per pixel and sample (the angle between
    the normal and the view direction is the pixel's), not per tap."""
    return 1.0 / (params.depth_base + params.depth_slope * np.arccos(cos_view))


def _edge_stop(n_s, d_s, n_p, d_p, scale, params: Params):
    """eq. 7 × eq. 8, `scale` the pixel's `depth_scale`. A back-facing sample normal counts as
    dot = 0 (the power of a negative dot would otherwise weigh opposite faces fully)."""
    w_n = np.maximum(params.normal_floor, np.maximum((n_s * n_p).sum(-1), 0.0) ** params.normal_power)
    w_d = np.exp(-np.abs(d_s - d_p) * scale)
    return w_n * w_d


def _tap(sample: SampleFrame, s, spatial, ctx, params, where=None):
    """One tap per pixel at texel s (N, 2): its weight (0 outside the frame, on a texel without
    geometry, or where `where` is False) and the texel's irradiance."""
    w_img, h_img = sample.size
    n_p, d_p, depth_scale, inside = ctx
    ok = inside & (s[:, 0] >= 0) & (s[:, 0] < w_img) & (s[:, 1] >= 0) & (s[:, 1] < h_img)
    if where is not None:
        ok &= where
    sx, sy = np.clip(s[:, 0], 0, w_img - 1), np.clip(s[:, 1], 0, h_img - 1)
    g = sample.gbuffer[sy, sx].astype(np.float64)
    ok &= g[:, 3] > 0
    w = np.where(ok, spatial * _edge_stop(g[:, :3], g[:, 3], n_p, d_p, depth_scale, params), 0.0)
    return w, sample.irradiance[sy, sx]


def ring_tap_bound(params: Params) -> float:
    """The most one outer tap can weigh: its flat spatial weight times eq. 7's most (1, or the
    floor if above it) times eq. 8's (1), with a margin for float rounding of a dot product of unit
    vectors, the squarings and exp (each within a few ulp of 1)."""
    return params.outer_weight * max(1.0, params.normal_floor) * params.ring_bound_margin


def _ring_sum(sample, base, offsets, w_inner, ctx, params, conditional: bool, stats: dict | None):
    """The outer ring's weight and weighted irradiance, tap by tap as the shader sums them. With
    `conditional`, a pixel stops before tap k once its sum so far plus what the remaining taps
    could add at most (`ring_tap_bound` each) is at most the inner weight: its ring can then no
    longer outweigh the inner window (Alg. 1's test `w_o > w_i`), so the result is the same as the
    full ring's, and its partial sum stays <= w_i, so it fails that test too."""
    wsum = np.zeros(len(base))
    isum = np.zeros((len(base), 3))
    active = np.ones(len(base), bool)
    bound = ring_tap_bound(params)
    taps = np.zeros(len(base), np.int64)
    for k, off in enumerate(offsets):
        if conditional:
            active &= ~(wsum + (len(offsets) - k) * bound <= w_inner)
        w, irr = _tap(sample, base + off, params.outer_weight, ctx, params, where=active)
        wsum += w
        isum += w[:, None] * irr
        taps += active
    if stats is not None:
        stats["ring_taps"] = taps
    return wsum, isum


def filter_sample(view: ViewBuffers, sample: SampleFrame, scale: float, params: Params, where=None, stats: dict | None = None):
    """Alg. 1 for every covered pixel (and where `where` (H, W) allows): (irradiance (H, W, 3),
    class (H, W) of NONE/INNER/OUTER), on the sample as packed for the shader (`pack_sample`).
    `stats`, if given, gets per pixel filtered the ring taps it evaluated ("ring_taps", flat)."""
    sample = pack_sample(sample)
    H, W = view.covered.shape
    mask = view.covered.ravel() if where is None else view.covered.ravel() & np.asarray(where).ravel()
    pos = view.position.reshape(-1, 3)[mask].astype(np.float64)
    n_p = view.normal.reshape(-1, 3)[mask].astype(np.float64)
    u, d_p, toward, inside = into_sample(sample.camera, sample.size, pos)
    cos_view = np.clip((n_p * toward).sum(-1), -1.0, 1.0)
    base = np.floor(u).astype(np.int64)
    ctx = (n_p, d_p, depth_scale(cos_view, params), inside)

    w_i, i_i = np.zeros(len(base)), np.zeros((len(base), 3))
    for off in inner_offsets():  # the window's weights are separable: 3 per axis
        d = u - (base + off + 0.5)
        w, irr = _tap(sample, base + off, window_gaussian(d[:, 0], params.sigma) * window_gaussian(d[:, 1], params.sigma), ctx, params)
        w_i += w
        i_i += w[:, None] * irr

    eps = params.no_weight_epsilon
    cls = np.where(w_i > eps, INNER, NONE)
    w, i = w_i, i_i
    if params.outer:
        w_o, i_o = _ring_sum(sample, base, outer_offsets(scale, params), w_i, ctx, params, params.conditional, stats)
        engaged = (w_o > w_i) & (w_o > eps)
        w = np.where(engaged, w_i + w_o, w_i)
        i = np.where(engaged[:, None], i_i + i_o, i_i)
        cls = np.where(engaged, OUTER, cls)
    irr = np.where((cls != NONE)[:, None], i / np.maximum(w, eps)[:, None], 0.0)

    out = np.zeros((H * W, 3))
    out[mask] = irr
    out_cls = np.zeros(H * W, np.int64)
    out_cls[mask] = cls
    return out.reshape(H, W, 3), out_cls.reshape(H, W)


def blend_samples(view: ViewBuffers, older: SampleFrame | None, newer: SampleFrame, scale: float,
                  params: Params, alpha: float = 1.0, background=(0.0, 0.0, 0.0), stats: dict | None = None,
                  sun: np.ndarray | None = None):
    """eq. 11–12 and the final blend, `sun` (H, W, 3: srssis.twin.sun.sun_light, where the client
    draws it) added to the irradiance. Returns (colour (H, W, 3) linear, irradiance, class of the
    newer sample). A sample without weight falls back to the other; both empty → the newer
    sample's mean irradiance (a flat estimate, never black noise). With `params.conditional` the
    older sample is filtered only where its estimate is used: where interpolation weighs it
    (alpha < 1) or the newer sample found no support. `stats` (optional) gets the fraction of
    covered pixels that filtered the older sample ("older_fraction")."""
    i_new, c_new = filter_sample(view, newer, scale, params)
    has_new = c_new != NONE
    a = float(np.clip(alpha, 0.0, 1.0)) if params.interpolate and older is not None else 1.0
    if older is not None:
        needed = ~has_new | (a < 1.0) if params.conditional else np.ones_like(has_new)
        i_old, c_old = filter_sample(view, older, scale, params, where=needed)
        has_old = c_old != NONE
    else:
        needed = np.zeros_like(has_new)
        i_old, has_old = np.zeros_like(i_new), np.zeros_like(has_new)
    if stats is not None:
        stats["older_fraction"] = float((needed & view.covered).sum() / max(view.covered.sum(), 1))
    both = has_new & has_old
    irr = np.where(both[..., None], (1 - a) * i_old + a * i_new,
                   np.where(has_new[..., None], i_new, np.where(has_old[..., None], i_old, np.asarray(newer.mean_irradiance, np.float64))))
    if sun is not None:
        irr = irr + sun
    colour = view.emissive + view.albedo * irr
    colour = np.where(view.covered[..., None], colour, np.asarray(background, np.float64))
    return colour, irr, c_new


def bilinear_irradiance(view: ViewBuffers, sample: SampleFrame, background=(0.0, 0.0, 0.0)):
    """Baseline: bilinear upsampling of the sample's irradiance at the reprojected position, no
    edge-stopping (texels without geometry are left out of the average)."""
    H, W = view.covered.shape
    mask = view.covered.ravel()
    pos = view.position.reshape(-1, 3)[mask].astype(np.float64)
    u, _, _, inside = into_sample(sample.camera, sample.size, pos)
    w_img, h_img = sample.size
    f = u - 0.5
    base = np.floor(f).astype(np.int64)
    frac = f - base
    wsum, isum = np.zeros(len(u)), np.zeros((len(u), 3))
    for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):
        sx, sy = base[:, 0] + dx, base[:, 1] + dy
        ok = inside & (sx >= 0) & (sx < w_img) & (sy >= 0) & (sy < h_img)
        sx, sy = np.clip(sx, 0, w_img - 1), np.clip(sy, 0, h_img - 1)
        ok &= sample.gbuffer[sy, sx, 3] > 0
        wt = np.where(ok, (frac[:, 0] if dx else 1 - frac[:, 0]) * (frac[:, 1] if dy else 1 - frac[:, 1]), 0.0)
        wsum += wt
        isum += wt[:, None] * sample.irradiance[sy, sx]
    irr = np.where((wsum > 0)[:, None], isum / np.maximum(wsum, 1e-12)[:, None], np.asarray(sample.mean_irradiance, np.float64))
    out = np.zeros((H * W, 3))
    out[mask] = irr
    out = out.reshape(H, W, 3)
    colour = view.emissive + view.albedo * out
    return np.where(view.covered[..., None], colour, np.asarray(background, np.float64)), out


def seen_by_sample(view: ViewBuffers, sample: SampleFrame, tolerance: float = 0.02) -> np.ndarray:
    """(H, W) bool: covered pixels whose surface point the sample saw — it reprojects inside the
    sample's frame and one of the 3×3 texels around it holds the same depth (within `tolerance`
    relative, plus 1 cm: a coarse texel on a slanted surface spans a range of depths), so it is
    neither out of frame nor occluded there."""
    H, W = view.covered.shape
    mask = view.covered.ravel()
    u, d_p, _, inside = into_sample(sample.camera, sample.size, view.position.reshape(-1, 3)[mask].astype(np.float64))
    w_img, h_img = sample.size
    base = np.floor(u).astype(np.int64)
    match = np.zeros(len(u), bool)
    for dx, dy in inner_offsets():
        sx, sy = np.clip(base[:, 0] + dx, 0, w_img - 1), np.clip(base[:, 1] + dy, 0, h_img - 1)
        d_s = sample.gbuffer[sy, sx, 3].astype(np.float64)
        match |= (d_s > 0) & (np.abs(d_s - d_p) <= tolerance * d_p + 0.01)
    seen = inside & match
    out = np.zeros(H * W, bool)
    out[mask] = seen
    return out.reshape(H, W)
