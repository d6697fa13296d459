"""Temporal accumulation of a live session's irradiance on the server (beyond the paper: its UE5
irradiance came denoised; a CPU server's live samples have tens of paths per pixel).

Diffuse irradiance at a surface point does not depend on where the camera is, so what the last
sample learnt stays true wherever the new one sees the same points. Each new sample reprojects
the previous sample's accumulated irradiance into its own pixels (`reproject`: its exact
pixel-centre world positions into the previous camera, bilinear over the four texels around,
each tap kept only where its depth and normal agree: a disocclusion or a new surface has no
history), then blends it with its own estimate in proportion to paths per pixel (`blend`): an
exponential average whose history counts for at most `max_history_spp` paths (the floor that
keeps resampling blur and lag bounded, as SVGF-style accumulators do), and for at most
`motion_history_spp` once the camera moved (a shorter history measured better in motion: the
constant's note says why). Below the cap, a camera at rest gives exactly the progressive average
of all its samples.

Plain arrays in and out (`History`, `Prior`), so a render worker elsewhere can do it too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srssis import conventions
from srssis.camera import Camera, project, view_depth, window_to_image


def settings() -> dict:
    return conventions.constants()["accumulate"]


@dataclass(frozen=True)
class History:
    """What a sample leaves for the next one: its accumulated (not denoised) irradiance, the paths
    per pixel behind it, and where its pixels are (from its exact pixel-centre rays)."""

    camera: Camera
    irradiance: np.ndarray  # (H, W, 3)
    length: np.ndarray  # (H, W) paths per pixel, 0 where invalid
    depth: np.ndarray  # (H, W) view depth, 0 where the ray missed
    normal: np.ndarray  # (H, W, 3) world unit normals
    valid: np.ndarray  # (H, W) bool
    sun: str = "sample"  # srssis.render.sun: whether the directional lights' direct light is in it ("sample") or not

    @classmethod
    def of(cls, sample) -> "History":
        """A finished sample's history (srssis.render.sampler.Sample: its accumulated irradiance)."""
        irradiance, length = sample.accumulated
        return cls(sample.camera, irradiance, length, sample.depth, sample.normal, sample.valid & sample.hit, sample.sun)


@dataclass(frozen=True)
class Prior:
    """A history reprojected into a new sample's pixels: 0 (and length 0) where it was rejected."""

    irradiance: np.ndarray  # (H, W, 3)
    length: np.ndarray  # (H, W) paths per pixel it stands for, at most max_history_spp


def _taps(history: History, position: np.ndarray):
    """For every point: the four history texels around its projection (int rows and columns,
    HxWx4 each), their bilinear weights (HxWx4), and the point's depth in the history camera."""
    h, w = history.valid.shape
    window = project(history.camera, position, w, h)
    image = window_to_image(window[..., :2], h)
    u, v = image[..., 0] - 0.5, image[..., 1] - 0.5  # texel-centre coordinates
    u0, v0 = np.floor(u), np.floor(v)
    fu, fv = u - u0, v - v0
    cols = np.stack([u0, u0 + 1, u0, u0 + 1], -1)
    rows = np.stack([v0, v0, v0 + 1, v0 + 1], -1)
    weights = np.stack([(1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv], -1)
    return rows, cols, weights, view_depth(history.camera, position)


def tap_agrees(history: History, rows, cols, expected_depth, normal) -> np.ndarray:
    """Whether each tap (rows, cols: HxWx4) is history of the point: on screen, valid, at the
    depth the point has in the history camera (within depth_tolerance of it) and facing the way
    the point's normal does (cosine ≥ normal_cos)."""
    s = settings()
    h, w = history.valid.shape
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w) & (expected_depth[..., None] > 0)
    r, c = np.clip(rows, 0, h - 1).astype(np.intp), np.clip(cols, 0, w - 1).astype(np.intp)
    depth = history.depth[r, c]
    close = np.abs(depth - expected_depth[..., None]) <= s["depth_tolerance"] * expected_depth[..., None]
    facing = (history.normal[r, c] * normal[..., None, :]).sum(-1) >= s["normal_cos"]
    return inside & history.valid[r, c] & close & facing


def at_rest(history: History, camera: Camera) -> bool:
    """Whether `camera` views from where the history's did (its pose and FOV; a jitter of the
    sample grid is still the same view)."""
    return bool(np.allclose(history.camera.matrix, camera.matrix, rtol=0, atol=1e-6)) and history.camera.fov == camera.fov


def history_cap(history: History, camera: Camera) -> float:
    """The paths a reprojected history may count for: max_history_spp at rest, motion_history_spp
    once the camera moved."""
    s = settings()
    return s["max_history_spp"] if at_rest(history, camera) else s["motion_history_spp"]


def reproject(history: History, camera: Camera, position: np.ndarray, normal: np.ndarray, valid: np.ndarray) -> Prior:
    """The history seen from a new sample's pixels (its camera; their world positions, normals,
    validity). A pixel whose centre ray found no surface (valid from a jittered path's hit) has none."""
    valid = valid & (np.linalg.norm(normal, axis=-1) > 0.5)
    rows, cols, weights, expected = _taps(history, position.astype(np.float64))
    keep = tap_agrees(history, rows, cols, expected, normal) & valid[..., None]
    h, w = history.valid.shape
    r, c = np.clip(rows, 0, h - 1).astype(np.intp), np.clip(cols, 0, w - 1).astype(np.intp)
    wk = np.where(keep, weights, 0.0)
    total = wk.sum(-1)
    found = total > 1e-6
    norm = np.where(found, total, 1.0)[..., None]
    irradiance = ((wk[..., None] * history.irradiance[r, c]).sum(-2) / norm).astype(np.float32)
    length = np.where(found, (wk * history.length[r, c]).sum(-1) / norm[..., 0], 0.0)
    length = np.minimum(length, history_cap(history, camera)).astype(np.float32)
    irradiance[~found] = 0
    return Prior(irradiance, length)


def blend(irradiance: np.ndarray, valid: np.ndarray, spp: int, prior: Prior | None) -> tuple[np.ndarray, np.ndarray]:
    """(accumulated irradiance HxWx3, paths per pixel behind it HxW): the sample's own estimate of
    `spp` paths and the prior's, each weighted by its paths. Invalid pixels are 0 and length 0."""
    own = np.where(valid, float(spp), 0.0).astype(np.float32)
    if prior is None:
        return np.where(valid[..., None], irradiance, 0).astype(np.float32), own
    length = np.where(valid, prior.length, 0.0).astype(np.float32)
    total = own + length
    mixed = (irradiance * own[..., None] + prior.irradiance * length[..., None]) / np.maximum(total, 1e-12)[..., None]
    return np.where(valid[..., None], mixed, 0).astype(np.float32), total
