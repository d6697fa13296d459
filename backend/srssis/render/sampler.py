"""The server's sampler: path-traces one low-resolution sample frame of a scene from a camera and
estimates its screen-space irradiance (paper eq. 4), with progressive refinement of a still view."""

from __future__ import annotations

import copy
import json
import logging
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Callable

import numpy as np

from srssis import SrssisError, conventions
from srssis.camera import Camera, sensor_dict, update_sensor
from srssis.scene.gltf import Scene, load_gltf
from srssis.scene.to_mitsuba import to_mitsuba
from srssis.render import centred, denoise
from srssis.render import sun as sun_modes
from srssis.render.accumulate import Prior, blend
from srssis.render.estimate import estimate_irradiance
from srssis.render.shapes import KERNELS, Shape, shape
from srssis.render.variant import mitsuba, select_variant

log = logging.getLogger(__name__)

DEFAULT_MAX_DEPTH = 8
MAX_DEPTH_RANGE = (1, 64)
PASS_SPP = 32  # progressive passes of this many paths per pixel keep kernels compiled once
PASS_COST = 2**21  # path samples per live job at most (fewer spp for larger images): the unit of live render work
STILL_PASS_COST = 2**19  # per progressive pass (stills, render, references): it holds live frames (README "Render work")
MAX_SENSORS = 8  # sensors (films) kept per sampler, one per padded size, least recently used dropped,
SENSOR_PIXELS = 2**22  # and at most this many film pixels in all (the last one used is always kept)
MAX_INTEGRATORS = 16  # integrators kept per sampler (one per spec), least recently used dropped

# progress(spp done so far, spp in all): called after every pass; raising from it stops the render.
Progress = Callable[[int, int], None]


def check_resolution(width: int, height: int, spp: int | None = None) -> None:
    limits = conventions.constants()["limits"]
    if not (1 <= width <= limits["max_side"] and 1 <= height <= limits["max_side"]):
        raise SrssisError(f"resolution {width}x{height} is out of range (1..{limits['max_side']} per side)")
    if width * height > limits["max_pixels"]:
        raise SrssisError(f"resolution {width}x{height} exceeds {limits['max_pixels']} pixels")
    if spp is not None and not 1 <= spp <= limits["max_spp"]:
        raise SrssisError(f"spp {spp} is out of range (1..{limits['max_spp']})")


def check_max_depth(max_depth: int) -> int:
    lo, hi = MAX_DEPTH_RANGE
    if not lo <= max_depth <= hi:
        raise SrssisError(f"max_depth {max_depth} is out of range ({lo}..{hi})")
    return int(max_depth)


def pass_plan(spp: int, pass_spp: int = PASS_SPP) -> list[int]:
    """The spp of each progressive pass of an spp-path render: full passes, then the remainder."""
    return [pass_spp] * (spp // pass_spp) + ([spp % pass_spp] if spp % pass_spp else [])


def spp_within(pixels: int, cost: int = PASS_COST) -> int:
    """The most paths per pixel a render of `pixels` can take within `cost` path samples (at least 1)."""
    return max(1, cost // max(1, pixels))


def pass_spp_for(width: int, height: int) -> int:
    """The spp of a full progressive pass at width × height: PASS_SPP, or fewer where that would
    exceed STILL_PASS_COST path samples (so no pass holds the render thread for long)."""
    return min(PASS_SPP, spp_within(width * height, STILL_PASS_COST))


def progressive_plan(width: int, height: int, spp: int) -> list[int]:
    """The passes of an spp-path progressive render at width × height (render_progressive's)."""
    return pass_plan(spp, pass_spp_for(width, height))


def pass_seed(seed: int, pass_index: int) -> int:
    """Seed of refinement pass k: pass 0 uses the seed itself, so one pass equals a plain render."""
    return (seed + pass_index * 0x9E3779B1) & 0xFFFFFFFF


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
    max_depth: int = DEFAULT_MAX_DEPTH  # the radiance integrator's path length limit
    prior: Prior | None = None  # an earlier view's accumulated irradiance, reprojected (accumulate.py)
    denoiser: str = denoise.OFF  # what cleans the irradiance before it is mapped (denoise.py)
    footprint: float = 0.0  # texels a texel's paths are spread over around its centre (0: all from it)
    sun: str = sun_modes.SAMPLE  # where the directional lights' direct light is (srssis.render.sun): "client": not in it

    @property
    def hit(self) -> np.ndarray:
        return np.linalg.norm(self.normal, axis=-1) > 0.5

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(irradiance, valid) of this sample's buffers: eq. 4. A sample with another irradiance
        estimator (srssis.render.direct.DirectSample) overrides this; it is computed once."""
        return estimate_irradiance(self.radiance, self.emission, self.albedo, self.hit)

    @cached_property
    def _estimated(self) -> tuple[np.ndarray, np.ndarray]:
        return self.estimate()

    @cached_property
    def accumulated(self) -> tuple[np.ndarray, np.ndarray]:
        """(irradiance, paths per pixel behind it): the estimate blended with the prior, if any."""
        irradiance, valid = self._estimated
        return blend(irradiance, valid, self.spp, self.prior)

    @cached_property
    def _cleaned(self) -> tuple[np.ndarray, float]:
        irradiance, length = self.accumulated
        if self.denoiser == denoise.OFF:
            return irradiance, 0.0
        return denoise.denoise(irradiance, self.valid, length)

    @property
    def irradiance(self) -> np.ndarray:
        """What is streamed: the estimate, accumulated with the prior and denoised as asked."""
        return self._cleaned[0]

    @property
    def raw_irradiance(self) -> np.ndarray:
        return self._estimated[0]

    @property
    def valid(self) -> np.ndarray:
        return self._estimated[1]

    @property
    def denoise_ms(self) -> float:
        return self._cleaned[1]

    @property
    def history_spp(self) -> float:
        """Mean paths per valid pixel behind the streamed irradiance (its own and the prior's)."""
        length = self.accumulated[1][self.valid]
        return float(length.mean()) if length.size else 0.0

    def finish(self) -> "Sample":
        """Computes the streamed irradiance now (in the render job, off the event loop)."""
        self._cleaned
        return self


class Sampler:
    """Renders sample frames of one scene. Keeps one Mitsuba sensor per padded film size (sizes and
    clip planes are quantised: srssis.render.shapes) and moves it per frame (no scene reload, no
    kernel recompile for a camera or seed change). `max_depth` is the default path length limit;
    render() takes another per call (one integrator per limit, one scene).

    `texel_centre` (default: constants irradiance.texel_centre): every path of a texel starts from
    the ray through its centre, the G-buffer's ray (srssis.render.centred), so a silhouette texel's
    irradiance is that of the surface the G-buffer names; off, paths are jittered over the texel (a
    film's anti-aliased pixel average: what a reference is). The scalar variant always jitters."""

    def __init__(self, scene: Scene | str | Path, max_depth: int = DEFAULT_MAX_DEPTH, texel_centre: bool | None = None):
        if texel_centre is None:
            texel_centre = bool(conventions.constants()["irradiance"]["texel_centre"])
        self.texel_centre = bool(texel_centre)
        self._sibling: Sampler | None = None  # texel_centred(not self.texel_centre), made on first use
        self.scene = scene if isinstance(scene, Scene) else load_gltf(scene)
        self.variant = select_variant()
        mi = mitsuba()
        t0 = time.perf_counter()
        self._mi_scene = to_mitsuba(self.scene)
        log.info("scene %s: %d triangles loaded into Mitsuba in %.0f ms", self.scene.path.name,
                 self.scene.triangle_count, 1000 * (time.perf_counter() - t0))
        self.max_depth = check_max_depth(max_depth)
        self._integrators = {
            "emission": mi.load_dict({"type": "path", "max_depth": 1}),
            "albedo": mi.load_dict({"type": "aov", "aovs": "albedo:albedo"}),
            "gbuffer": mi.load_dict({"type": "aov", "aovs": "normal:sh_normal,position:position"}),  # scalar_rgb only
        }
        self._sensors: OrderedDict[tuple[int, int], object] = OrderedDict()
        self._loaded: OrderedDict[str, object] = OrderedDict()  # integrator() by spec: the radiance's per max_depth, others'

    def texel_centred(self, on: bool) -> "Sampler":
        """This sampler with texel-centred paths on or off: itself, or a sibling sharing its loaded
        scene, sensors and integrators (kept, so its kernels are counted once)."""
        if bool(on) == self.texel_centre:
            return self
        if self._sibling is None:
            sibling = copy.copy(self)
            sibling.texel_centre, sibling._sibling = bool(on), None
            self._sibling = sibling
        return self._sibling

    def _sensor(self, view: Shape):
        """The sensor for a shape's padded film, moved to its render camera (LRU, per padded size)."""
        mi = mitsuba()
        camera, width, height = view.render_camera, view.render_width, view.render_height
        key = (width, height)
        if key not in self._sensors:
            while self._sensors and (len(self._sensors) >= MAX_SENSORS
                                     or sum(w * h for w, h in self._sensors) + width * height > SENSOR_PIXELS):
                self._sensors.popitem(last=False)
            self._sensors[key] = mi.load_dict(sensor_dict(camera, width, height))
        else:
            self._sensors.move_to_end(key)
            params = mi.traverse(self._sensors[key])
            update_sensor(params, camera, width, height, prefix="")
        return self._sensors[key]

    def _run(self, integrator, spec_key: str, view: Shape, spp: int, seed: int) -> np.ndarray:
        """One Mitsuba render of a shape (every channel, float32, cropped to the sample)."""
        KERNELS.use((id(self), spec_key, view.key()))
        sensor = self._sensor(view)
        image = mitsuba().render(self._mi_scene, sensor=sensor, integrator=integrator, spp=spp, seed=seed)
        return view.crop(np.array(image, dtype=np.float32))

    def _integrator(self, name: str, max_depth: int, sun: str = sun_modes.SAMPLE):
        if name != "radiance":
            return self._integrators[name]
        return self.integrator(sun_modes.radiance_spec(max_depth, sun))

    def integrator(self, spec: dict):
        """The Mitsuba integrator of `spec` (a plain, JSON-able load_dict dictionary; a registered
        plugin's type too), loaded once per sampler (the last MAX_INTEGRATORS specs kept)."""
        key = json.dumps(spec, sort_keys=True)
        if key in self._loaded:
            self._loaded.move_to_end(key)
            return self._loaded[key]
        while len(self._loaded) >= MAX_INTEGRATORS:
            self._loaded.popitem(last=False)
        integrator = self._loaded[key] = mitsuba().load_dict(spec)
        return integrator

    def render_integrator(self, integrator, camera: Camera, width: int, height: int, spp: int, seed: int = 0) -> np.ndarray:
        """What another integrator renders of this scene: every channel it writes (RGB, then its
        AOVs), float32 (H, W, C), row 0 at the top, through this sampler's sensor for the size (the
        camera given the aspect width / height and snapped clip planes, as render() does).
        `integrator` is a loaded Mitsuba integrator or the spec to load one from (see integrator())."""
        check_resolution(width, height, spp)
        key = json.dumps(integrator, sort_keys=True) if isinstance(integrator, dict) else f"loaded@{id(integrator)}"
        if isinstance(integrator, dict):
            integrator = self.integrator(integrator)
        return self._run(integrator, key, shape(camera, width, height), spp, seed)

    def _render(self, name: str, view: Shape, spp: int, seed: int, max_depth: int = DEFAULT_MAX_DEPTH,
                sun: str = sun_modes.SAMPLE) -> np.ndarray:
        """One buffer of a jittered pass (Mitsuba's film: paths spread over each texel)."""
        key = f"{name}/{max_depth}" + (sun_modes.kernel_tag(sun) if name == "radiance" else "")
        return self._run(self._integrator(name, max_depth, sun), key, view, spp, seed)

    def _gbuffer(self, view: Shape, seed: int):
        """World normal, position and hit mask of the ray through each pixel's centre, as a
        rasterizer's G-buffer sees it (no blending across silhouettes); normals face the camera."""
        mi = mitsuba()
        if self.variant.startswith("scalar"):  # no vectorised rays: one jittered path per pixel instead
            g = self._render("gbuffer", view, 1, seed)
            normal, position = g[..., 0:3], g[..., 3:6]
            length = np.linalg.norm(normal, axis=-1, keepdims=True)
            return normal / np.maximum(length, 1e-12), position, length[..., 0] > 0.5
        import drjit as dr

        KERNELS.use((id(self), "gbuffer", view.key()))
        sensor = self._sensor(view)
        width, height = view.render_width, view.render_height
        index = dr.arange(mi.UInt32, width * height)
        # the centred paths' own ray (a hair off the exact centre, which slips through triangle edges)
        ox, oy = centred.film_offset(view)
        film = mi.Point2f((mi.Float(index % width) + ox) / width, (mi.Float(index // width) + oy) / height)
        ray, _ = sensor.sample_ray(0.0, 0.5, film, mi.Point2f(0.5, 0.5))
        si = self._mi_scene.ray_intersect(ray)
        dims = (height, width, 3)
        normal = view.crop(np.array(si.sh_frame.n, dtype=np.float64).T.reshape(dims))
        position = view.crop(np.array(si.p, dtype=np.float64).T.reshape(dims))
        direction = view.crop(np.array(ray.d, dtype=np.float64).T.reshape(dims))
        normal *= np.where((normal * direction).sum(-1, keepdims=True) > 0, -1.0, 1.0)
        return normal, position, view.crop(np.array(si.is_valid()).reshape(height, width))

    def _pass(self, view: Shape, spp: int, seed: int, max_depth: int, footprint: float = 0.0, sun: str = sun_modes.SAMPLE) -> dict:
        centred_rays = self.texel_centre and not self.variant.startswith("scalar")  # scalar: no vectorised rays
        if (view.camera.jittered or footprint > 0) and not centred_rays:
            raise ValueError("a jittered sample or a footprint needs texel-centred rays (irradiance.texel_centre) and a vectorised variant")
        tag = f"radiance/{max_depth}" + sun_modes.kernel_tag(sun)
        if centred_rays:
            return centred.render_pass(self._mi_scene, self._sensor(view), view, spp, seed, self._integrator("radiance", max_depth, sun),
                                       self._integrators["emission"], self._integrators["albedo"], owner=id(self),
                                       tag=tag, footprint=footprint)
        # Jittered: same seed and spp, so albedo averages exactly the sub-pixel rays that radiance did.
        return {name: self._render(name, view, spp, seed, max_depth, sun) for name in ("radiance", "emission", "albedo")}

    def render(self, camera: Camera, width: int, height: int, spp: int, seed: int = 0, max_depth: int | None = None,
               footprint: float = 0.0, sun: str = sun_modes.SAMPLE) -> Sample:
        """A sample of `camera` at width × height. Its camera is the one it was rendered with:
        aspect width / height, near and far snapped (srssis.render.shapes). `footprint`: texels its
        texels' paths spread over around their centres (centred.footprint_buffers; 0: none). `sun`:
        "client" leaves the directional lights' direct light at the first hit out (srssis.render.sun)
        where the scene has one the client can draw (the sample's `sun` says what it is)."""
        centred.check_footprint(footprint)
        sun = sun_modes.effective(self.scene, sun)
        check_resolution(width, height, spp)
        max_depth = self.max_depth if max_depth is None else check_max_depth(max_depth)
        view = shape(camera, width, height)
        camera = view.camera
        t0 = time.perf_counter()
        buffers = self._pass(view, spp, seed, max_depth, footprint, sun)
        normal, position, hit = self._gbuffer(view, seed)
        normal = np.where(hit[..., None], normal, 0).astype(np.float32)
        depth = np.where(hit, (position - camera.position) @ camera.forward, 0).astype(np.float32)
        return Sample(camera=camera, width=width, height=height, spp=spp, seed=seed, passes=1,
                      depth=depth, normal=normal, position=position.astype(np.float32),
                      render_ms=1000 * (time.perf_counter() - t0), variant=self.variant, max_depth=max_depth,
                      footprint=float(footprint), sun=sun, **buffers)

    def refine(self, sample: Sample, spp: int) -> Sample:
        """Progressive accumulation: spp more paths per pixel for the same camera and resolution."""
        check_resolution(sample.width, sample.height, spp)
        t0 = time.perf_counter()
        new = self._pass(shape(sample.camera, sample.width, sample.height), spp, pass_seed(sample.seed, sample.passes), sample.max_depth,
                         sample.footprint, sample.sun)
        total = sample.spp + spp
        mixed = {k: (getattr(sample, k) * sample.spp + new[k] * spp) / total for k in new}
        return replace(sample, spp=total, passes=sample.passes + 1,
                       render_ms=sample.render_ms + 1000 * (time.perf_counter() - t0), **mixed)

    def render_progressive(self, camera: Camera, width: int, height: int, spp: int, seed: int = 0,
                           max_depth: int | None = None, progress: Progress | None = None,
                           start: Sample | None = None, on_pass: Callable[[Sample], None] | None = None,
                           footprint: float = 0.0, sun: str = sun_modes.SAMPLE) -> Sample:
        """An spp-path render in passes of PASS_SPP (fewer spp per pass above STILL_PASS_COST path samples:
        progressive_plan): what `srssis render`, the still-frame service and the references all do,
        so the same inputs give the same bits everywhere. Raising from `progress` stops it there.

        `start`, a sample of the same view made of this render's first passes (an earlier, shorter
        render of it), is continued instead of begun anew: the result is bit-identical. `on_pass`
        sees the sample after every pass (to checkpoint it), then `progress` the spp count."""
        check_resolution(width, height, spp)
        sun = sun_modes.effective(self.scene, sun)  # what its passes are, and what a start must be
        plan = progressive_plan(width, height, spp)
        sample = start
        if sample is None:
            sample = self.render(camera, width, height, plan[0], seed, max_depth, footprint, sun)
        elif (sample.spp != sum(plan[:sample.passes]) or (sample.width, sample.height, sample.seed) != (width, height, seed)
              or (max_depth is not None and max_depth != sample.max_depth) or sample.footprint != footprint
              or sample.sun != sun):
            raise ValueError(f"a {sample.spp} spp sample in {sample.passes} passes ({sample.width}x{sample.height}, seed "
                             f"{sample.seed}) does not begin a {width}x{height} {spp} spp render with seed {seed}")
        for n in [None, *plan[sample.passes:]]:
            if n is not None:
                sample = self.refine(sample, n)
            if on_pass is not None:
                on_pass(sample)
            if progress is not None:
                progress(sample.spp, spp)
        return sample
