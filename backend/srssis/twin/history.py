"""NumPy twin of the client's display-resolution irradiance history (web/passes/HistoryPass.js,
web/shaders/history.glsl, history_update.frag.glsl, and its use in superres.frag.glsl).

Beyond the paper: each sample's irradiance is known at its texels' centres only. When a new sample
arrives, every display pixel looks up the newest sample's texel its point falls in (`direct_hits`):
that texel's irradiance, weighted by its paths and by how close the texel's centre ray lands to the
pixel's point (spp · (1 − d / radius)², d in display pixels, 0 from 0.75 pixels away at rest,
from `motion_radius_texels` of a texel once the camera moved: `hit_radius`), kept where depth and
normal agree. The history adds it to what it had for the same point (`lookup`: the point projected
into the camera the history was written at, the nearest texel, kept where depth and normal agree),
a weighted mean whose weight is capped at `max_weight` hits of the newest sample's paths, and
multiplied by `prior_decay` (from `motion_decay`) once the camera moved. A sample that refines the last one (its
view, more paths) replaces it instead. The history the frame reads is its hits filtered over each
pixel's 3 × 3 neighbours (`spatial`). Every frame then mixes that with the joint bilateral estimate
(`blend`), which counts for `filter_weight` exact hits of the newest sample (nothing where no sample
saw the point), more while a resting view's jitter cycle is incomplete (`filter_boost`), less where
it disagrees with the history beyond the history's noise (`agreement`).

At rest with jittered samples (the texel grid moved by a k × k Halton sequence of display-pixel
steps), every pixel gets one exact hit per cycle: after k² samples the image holds full-resolution
irradiance, shadow edges included. In motion, a point seen by an earlier sample keeps its light when
the newest cannot see it.

Images are row 0 at the bottom, as WebGL holds them (srssis.twin.superres's conventions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srssis import conventions
from srssis.camera import Camera
from srssis.twin.superres import SampleFrame, ViewBuffers, window_gaussian, into_sample


def settings() -> dict:
    return {k: v for k, v in conventions.constants()["history"].items() if not k.startswith("_")}


@dataclass
class HistoryFrame:
    """The history as the client holds it: written at a display camera, per pixel (bottom-up)."""

    camera: Camera
    depth: np.ndarray  # (H, W) view depth in `camera`, 0 = empty
    normal: np.ndarray  # (H, W, 3)
    irradiance: np.ndarray  # (H, W, 3)
    weight: np.ndarray  # (H, W)

    @property
    def size(self) -> tuple[int, int]:
        return self.depth.shape[1], self.depth.shape[0]


def _agrees(depth, normal, expected_depth, point_normal, s: dict) -> np.ndarray:
    return ((depth > 0) & (np.abs(depth - expected_depth) <= s["depth_tolerance"] * expected_depth)
            & ((normal * point_normal).sum(-1) >= s["normal_cos"]))


def _texels_under(camera: Camera, size: tuple[int, int], position: np.ndarray):
    """Each point's place in an image of `size` seen by `camera`: its continuous texel coordinates
    (N, 2), the texel it falls in (N, 2), that texel's indices clipped into the image (tx, ty), its
    view depth, and whether it falls inside the image."""
    w, h = size
    u, depth, _, inside = into_sample(camera, size, position)
    t = np.floor(u).astype(np.int64)
    inside &= (t[:, 0] >= 0) & (t[:, 0] < w) & (t[:, 1] >= 0) & (t[:, 1] < h)
    return u, t, (np.clip(t[:, 0], 0, w - 1), np.clip(t[:, 1], 0, h - 1)), depth, inside


def lookup(history: HistoryFrame | None, position: np.ndarray, normal: np.ndarray, s: dict | None = None):
    """The history at points (N, 3) with normals (N, 3): (irradiance (N, 3), weight (N,)), weight 0
    where the nearest history texel is off screen, empty, or another surface."""
    s = s or settings()
    n = len(position)
    if history is None:
        return np.zeros((n, 3)), np.zeros(n)
    _, _, (tx, ty), depth, inside = _texels_under(history.camera, history.size, position)
    ok = inside & _agrees(history.depth[ty, tx], history.normal[ty, tx], depth, normal, s) & (history.weight[ty, tx] > 0)
    return np.where(ok[:, None], history.irradiance[ty, tx], 0.0), np.where(ok, history.weight[ty, tx], 0.0)


def hit_radius(magnification: float, moved: bool, s: dict | None = None) -> float:
    """The display pixels around a texel's centre ray that its hit reaches: `radius_px` at rest, where
    a jitter cycle lands a texel centre on every pixel; once the camera moved, where the centres land
    anywhere, `motion_radius_texels` of a texel (not less than `radius_px`)."""
    s = s or settings()
    return max(s["radius_px"], s["motion_radius_texels"] * magnification) if moved else s["radius_px"]


def direct_hits(sample: SampleFrame, position: np.ndarray, normal: np.ndarray, magnification: float, spp: float,
                radius: float, s: dict | None = None):
    """The newest sample's texel under each point: (irradiance (N, 3), weight (N,)), the weight
    spp · (1 − d / radius)² (0 beyond; radius: hit_radius) of the point's distance d from the
    texel's centre, in display pixels (texels × magnification), 0 off the sample or where depth or
    normal disagree."""
    s = s or settings()
    u, t, (tx, ty), d_p, inside = _texels_under(sample.camera, sample.size, position)
    texel = sample.gbuffer[ty, tx]
    ok = inside & _agrees(texel[:, 3], texel[:, :3], d_p, normal, s)
    d = np.linalg.norm((u - (t + 0.5)) * magnification, axis=1)
    weight = spp * (1.0 - np.minimum(d / radius, 1.0)) ** 2
    return np.where(ok[:, None], sample.irradiance[ty, tx], 0.0), np.where(ok, weight, 0.0)


def prior_decay(magnification: float, moved: bool, s: dict | None = None) -> float:
    """What the history's weight is multiplied by before a sample's hits are added: 1 at rest;
    once the camera moved, motion_decay^((2 / k)^motion_decay_power) at magnification k (k ≥ 2):
    motion_decay at ×2, and nearer 1 at ×4, where a pixel's own hit (its texel's jitter landing on
    it) comes once in a cycle of k² samples. HistoryPass.priorDecay."""
    s = s or settings()
    if not moved:
        return 1.0
    return s["motion_decay"] ** ((2.0 / max(magnification, 2.0)) ** s["motion_decay_power"])


def update(history: HistoryFrame | None, view: ViewBuffers, camera: Camera, sample: SampleFrame, magnification: float,
           spp: float, s: dict | None = None, moved: bool = False) -> HistoryFrame:
    """The history after `sample` (of `spp` paths per texel) came, written at the display camera
    `camera` over the display pixels `view` covers (its pixel-centre points and normals). A sample
    that refines the one taken in last (its view, more paths) is taken in over the history from
    before that one (HistoryPass.update), so it replaces it. `moved`: the sample's view (its jitter
    aside) is not the last one's: the history's weight decays (`prior_decay`), and the new hits
    reach `hit_radius`."""
    s = s or settings()
    h, w = view.covered.shape
    mask = view.covered.ravel()
    pos = view.position.reshape(-1, 3)[mask].astype(np.float64)
    nrm = view.normal.reshape(-1, 3)[mask].astype(np.float64)
    prior, prior_w = lookup(history, pos, nrm, s)
    prior_w = np.minimum(prior_w, s["max_weight"] * spp) * prior_decay(magnification, moved, s)
    hit, hit_w = direct_hits(sample, pos, nrm, magnification, spp, hit_radius(magnification, moved, s), s)
    total = prior_w + hit_w
    mean = (prior * prior_w[:, None] + hit * hit_w[:, None]) / np.maximum(total, 1e-12)[:, None]
    depth = into_sample(camera, (w, h), pos)[1]
    out = HistoryFrame(camera, np.zeros((h, w)), np.zeros((h, w, 3)), np.zeros((h, w, 3)), np.zeros((h, w)))
    out.depth.reshape(-1)[mask] = depth
    out.normal.reshape(-1, 3)[mask] = nrm
    out.irradiance.reshape(-1, 3)[mask] = np.where(total[:, None] > 0, mean, 0.0)
    out.weight.reshape(-1)[mask] = total
    return out


HALF_MAX = 65504.0  # the history texel's weight is a half float


def _luminance(irradiance: np.ndarray) -> np.ndarray:
    return irradiance @ np.asarray(conventions.constants()["display"]["luminance"])


def spatial(history: HistoryFrame | None, s: dict | None = None) -> HistoryFrame | None:
    """The history as the SR pass reads it (HistoryFilterPass): each pixel's hits and its 3 × 3
    neighbours' where they are its surface (depth and normal agree), each counting its paths times
    the SR's inner Gaussian (spatial_sigma_px, minus its value at 1.5 pixels) times a range term
    exp(−(r √w / spatial_range)²) (r the two luminances' difference over the larger, w the
    centre's paths); the weight is the mean's effective paths (Σ a w)² / Σ a² w. Depth and normal
    stay the centre's."""
    s = s or settings()
    sigma = s["spatial_sigma_px"]
    if history is None or sigma <= 0:
        return history
    h, w = history.depth.shape
    g = window_gaussian(np.array([0.0, 1.0]), sigma)  # the SR inner window's, at 0 and 1 pixel
    centre_lum = _luminance(history.irradiance)
    noise = np.where(history.weight > 0, np.sqrt(np.maximum(history.weight, 0.0)), 0.0) / s["spatial_range"] if s["spatial_range"] > 0 \
        else np.zeros((h, w))
    sw, sw2, si = np.zeros((h, w)), np.zeros((h, w)), np.zeros((h, w, 3))
    pad = lambda a: np.pad(a, [(1, 1), (1, 1)] + [(0, 0)] * (a.ndim - 2))  # noqa: E731
    depth, normal, irr, weight = (pad(a) for a in (history.depth, history.normal, history.irradiance, history.weight))
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            window = (slice(1 + dy, 1 + dy + h), slice(1 + dx, 1 + dx + w))
            q_w, q_i = weight[window], irr[window]
            ok = (q_w > 0) & _agrees(depth[window], normal[window], history.depth, history.normal, s)
            q_lum = _luminance(q_i)
            r = np.abs(centre_lum - q_lum) / np.maximum(np.maximum(centre_lum, q_lum), 1e-6) * noise
            a = np.where(ok, g[abs(dx)] * g[abs(dy)] * np.exp(-r * r), 0.0)
            sw += a * q_w
            sw2 += a * a * q_w
            si += (a * q_w)[..., None] * q_i
    valid = history.depth > 0
    mean = np.where((valid & (sw > 0))[..., None], si / np.maximum(sw, 1e-30)[..., None], 0.0)
    total = np.where(valid & (sw2 > 0), np.minimum(sw * sw / np.maximum(sw2, 1e-30), HALF_MAX), 0.0)
    return HistoryFrame(history.camera, history.depth, history.normal, np.where(valid[..., None], mean, history.irradiance),
                        np.where(valid, total, history.weight))


def filter_boost(grids: int, cycle: int, s: dict | None = None, moved: bool = False) -> float:
    """How much more the filter's estimate counts while a resting view's jitter cycle of `cycle`
    grids has `grids` of them taken in: (cycle / grids)^power until it is complete, 1 after it,
    for unjittered samples (grids 0) and once the camera moved (a moving view's jittered sample is
    no cycle's, and its hits reach the whole texel: hit_radius). HistoryPass.filterBoost."""
    s = s or settings()
    return (cycle / grids) ** s["incomplete_cycle_power"] if 0 < grids < cycle and not moved else 1.0


def agreement(hist: np.ndarray, hist_w: np.ndarray, filtered: np.ndarray, s: dict) -> np.ndarray:
    """How much of its share the filter's estimate keeps beside a history of weight w (paths):
    exp(−(r √w / filter_agreement)²), r the two luminances' difference over the larger. Within the
    history's noise (relative, about 1 / √w) it keeps its share and cleans it; beyond (a shadow edge
    or a column the filter blurred across) the pixel's own hits hold it. 1 where filter_agreement
    is 0."""
    if not s["filter_agreement"]:
        return np.ones(len(hist_w))
    a, b = _luminance(hist), _luminance(filtered)
    r = np.abs(a - b) / np.maximum(np.maximum(a, b), 1e-6)
    return np.exp(-np.square(r * np.sqrt(np.maximum(hist_w, 0.0)) / s["filter_agreement"]))


def blend(history: HistoryFrame | None, view: ViewBuffers, irradiance: np.ndarray, supported: np.ndarray, spp: float,
          s: dict | None = None, boost: float = 1.0) -> np.ndarray:
    """A frame's irradiance (H, W, 3): the history's mean (as the SR pass reads it: `spatial`) where
    it has weight w, mixed with the
    joint bilateral estimate `irradiance` of the newest sample (`spp` paths), which counts for
    filter_weight · spp where `supported` (a sample saw the point), and not at all elsewhere: the
    filter's estimate averages several texels (less noise), the history's holds each pixel's own
    point (no blur), and at rest after a jitter cycle (w ≈ spp) they share the pixel. `boost`:
    filter_boost while the cycle is incomplete."""
    s = s or settings()
    pos = view.position.reshape(-1, 3).astype(np.float64)
    nrm = view.normal.reshape(-1, 3).astype(np.float64)
    hist, hist_w = lookup(spatial(history, s), pos, nrm, s)
    own = np.where(supported.ravel(), s["filter_weight"] * boost * spp, 0.0)
    flat = irradiance.reshape(-1, 3)
    own = own * agreement(hist, hist_w, flat, s)
    mixed = np.where((hist_w > 0)[:, None], (hist * hist_w[:, None] + flat * own[:, None]) / np.maximum(hist_w + own, 1e-12)[:, None], flat)
    return mixed.reshape(irradiance.shape)
