"""The server's sampler: path-traces one low-resolution sample frame of a scene from a camera and
estimates its screen-space irradiance (paper eq. 4), with progressive refinement of a still view."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from . import SrssisError, shared
from .camera import Camera, sensor_dict, update_sensor
from .gltf import Scene, load_gltf
from .scene import to_mitsuba
from .variant import mitsuba, select_variant

log = logging.getLogger(__name__)

DEFAULT_MAX_DEPTH = 8
GBUFFER_SPP = 1  # one ray per pixel, as a rasterizer's G-buffer: no blending across silhouettes


def check_resolution(width: int, height: int, spp: int | None = None) -> None:
    limits = shared.constants()["limits"]
    if not (1 <= width <= limits["max_side"] and 1 <= height <= limits["max_side"]):
        raise SrssisError(f"resolution {width}x{height} is out of range (1..{limits['max_side']} per side)")
    if width * height > limits["max_pixels"]:
        raise SrssisError(f"resolution {width}x{height} exceeds {limits['max_pixels']} pixels")
    if spp is not None and not 1 <= spp <= limits["max_spp"]:
        raise SrssisError(f"spp {spp} is out of range (1..{limits['max_spp']})")


def pass_seed(seed: int, pass_index: int) -> int:
    """Seed of refinement pass k: pass 0 uses the seed itself, so one pass equals a plain render."""
    return (seed + pass_index * 0x9E3779B1) & 0xFFFFFFFF


def estimate_irradiance(radiance, emission, albedo, hit):
    """eq. 4, I = (L − Le) / albedo per channel, with where it is undefined made explicit.

    A channel whose albedo is ≈ 0 takes the mean of the pixel's defined channels; a pixel that hit
    geometry but has no defined channel takes the mean of its defined neighbours; a pixel whose
    ray missed is 0 and invalid. Returns (irradiance float32 HxWx3, valid bool HxW), never NaN.
    """
    eps = shared.constants()["irradiance"]["albedo_epsilon"]
    defined = albedo > eps
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(defined, np.maximum(radiance - emission, 0) / np.where(defined, albedo, 1), 0)
    count = defined.sum(-1, keepdims=True)
    mean = ratio.sum(-1, keepdims=True) / np.maximum(count, 1)
    irr = np.where(defined, ratio, mean)
    valid = count[..., 0] > 0
    irr = _fill_from_neighbours(irr, valid, hit & ~valid)
    valid = valid | (hit & (irr.sum(-1) > 0))
    irr[~valid] = 0
    return np.nan_to_num(irr, nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32), valid


def _fill_from_neighbours(irr, valid, holes, iterations: int = 8):
    if not holes.any():
        return irr
    irr, known = irr.copy(), valid.copy()
    for _ in range(iterations):
        todo = holes & ~known
        if not todo.any():
            break
        w = np.pad(known.astype(np.float32), 1)
        v = np.pad(irr * known[..., None], ((1, 1), (1, 1), (0, 0)))
        h, wd = known.shape
        wsum = sum(w[dy : dy + h, dx : dx + wd] for dy in range(3) for dx in range(3))
        vsum = sum(v[dy : dy + h, dx : dx + wd] for dy in range(3) for dx in range(3))
        fill = todo & (wsum > 0)
        irr[fill] = vsum[fill] / wsum[fill][:, None]
        known = known | fill
    return irr


@dataclass
class Sample:
    """One sample frame: per-pixel means over `spp` paths (row 0 is the image's top row)."""

    camera: Camera  # as rendered: aspect = width / height
    width: int
    height: int
    spp: int
    seed: int
    passes: int
    radiance: np.ndarray  # (H, W, 3) linear
    emission: np.ndarray  # (H, W, 3) emitted radiance seen directly (first hit or environment)
    albedo: np.ndarray  # (H, W, 3) same sub-pixel samples as radiance
    depth: np.ndarray  # (H, W) view-space depth in metres, 0 where the ray missed
    normal: np.ndarray  # (H, W, 3) world-space unit shading normal, 0 where the ray missed
    position: np.ndarray  # (H, W, 3) world-space hit position
    render_ms: float
    variant: str = field(default_factory=select_variant)

    @property
    def hit(self) -> np.ndarray:
        return np.linalg.norm(self.normal, axis=-1) > 0.5

    @cached_property
    def _irradiance(self):
        return estimate_irradiance(self.radiance, self.emission, self.albedo, self.hit)

    @property
    def irradiance(self) -> np.ndarray:
        return self._irradiance[0]

    @property
    def valid(self) -> np.ndarray:
        return self._irradiance[1]


class Sampler:
    """Renders sample frames of one scene. Keeps one Mitsuba sensor per resolution and moves it per
    frame (no scene reload, no kernel recompile for a camera or seed change)."""

    def __init__(self, scene: Scene | str | Path, max_depth: int = DEFAULT_MAX_DEPTH):
        self.scene = scene if isinstance(scene, Scene) else load_gltf(scene)
        self.variant = select_variant()
        mi = mitsuba()
        t0 = time.perf_counter()
        self._mi_scene = to_mitsuba(self.scene)
        log.info("scene %s: %d triangles loaded into Mitsuba in %.0f ms", self.scene.path.name,
                 self.scene.triangle_count, 1000 * (time.perf_counter() - t0))
        self._integrators = {
            "radiance": mi.load_dict({"type": "path", "max_depth": max_depth}),
            "emission": mi.load_dict({"type": "path", "max_depth": 1}),
            "albedo": mi.load_dict({"type": "aov", "aovs": "albedo:albedo"}),
            "gbuffer": mi.load_dict({"type": "aov", "aovs": "normal:sh_normal,position:position"}),
        }
        self._sensors: dict[tuple[int, int], object] = {}

    def _sensor(self, camera: Camera, width: int, height: int):
        mi = mitsuba()
        key = (width, height)
        if key not in self._sensors:
            self._sensors[key] = mi.load_dict(sensor_dict(camera, width, height))
        else:
            params = mi.traverse(self._sensors[key])
            update_sensor(params, camera, width, height, prefix="")
        return self._sensors[key]

    def _render(self, name: str, sensor, spp: int, seed: int) -> np.ndarray:
        mi = mitsuba()
        image = mi.render(self._mi_scene, sensor=sensor, integrator=self._integrators[name], spp=spp, seed=seed)
        return np.array(image, dtype=np.float32)

    def _pass(self, camera: Camera, width: int, height: int, spp: int, seed: int) -> dict:
        sensor = self._sensor(camera, width, height)
        # Same seed and spp: albedo averages exactly the sub-pixel rays that radiance did, so their
        # ratio is right at texture and silhouette edges.
        return {name: self._render(name, sensor, spp, seed) for name in ("radiance", "emission", "albedo")}

    def render(self, camera: Camera, width: int, height: int, spp: int, seed: int = 0) -> Sample:
        check_resolution(width, height, spp)
        camera = camera.with_aspect(width / height)
        t0 = time.perf_counter()
        buffers = self._pass(camera, width, height, spp, seed)
        g = self._render("gbuffer", self._sensor(camera, width, height), GBUFFER_SPP, seed)
        normal, position = g[..., 0:3], g[..., 3:6]
        length = np.linalg.norm(normal, axis=-1, keepdims=True)
        hit = length[..., 0] > 0.5
        normal = np.where(hit[..., None], normal / np.maximum(length, 1e-12), 0).astype(np.float32)
        depth = np.where(hit, (position - camera.position) @ camera.forward, 0).astype(np.float32)
        return Sample(camera=camera, width=width, height=height, spp=spp, seed=seed, passes=1,
                      depth=depth, normal=normal, position=position.astype(np.float32),
                      render_ms=1000 * (time.perf_counter() - t0), variant=self.variant, **buffers)

    def refine(self, sample: Sample, spp: int) -> Sample:
        """Progressive accumulation: spp more paths per pixel for the same camera and resolution."""
        check_resolution(sample.width, sample.height, spp)
        t0 = time.perf_counter()
        new = self._pass(sample.camera, sample.width, sample.height, spp, pass_seed(sample.seed, sample.passes))
        total = sample.spp + spp
        mixed = {k: (getattr(sample, k) * sample.spp + new[k] * spp) / total for k in new}
        return replace(sample, spp=total, passes=sample.passes + 1,
                       render_ms=sample.render_ms + 1000 * (time.perf_counter() - t0), **mixed)
