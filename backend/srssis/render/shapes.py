"""What the JIT sees of a sample: sizes and clip planes quantised to a small set, and the kernels
compiled for them kept within a bound.

Mitsuba bakes a film's width and height and a sensor's near and far clip into its kernels as
literals, so every new value costs a compile (1.1–2.9 s here) and memory that Dr.Jit keeps (≈ 0.7 MB
per value), reachable from any client (FACTS.md "JIT per shape"). Where a sample enters the sampler:

- **Size**: each side is rendered at the next value of a ladder (multiples of 16 up to 256, then
  8 steps per octave: at most 12.5 % more per side), plus one where the difference would be odd, so
  the requested pixels sit centred in the padded film. The padded film keeps the requested pixel
  pitch (vertical fov widened so that tan(fov'/2) / H' = tan(fov/2) / H) and is cropped back, so
  pixel (i, j) of the sample is exactly the ray the request's camera puts through it: the client's
  G-buffer, rasterized from the sample's camera at the sample's size, sees the same rays.
- **Clip planes**: near is snapped down and far up to a power of two (within the camera schema's
  range). Rendering sees a little more than asked, never less, and the sample's camera says which
  planes were used (the metadata stays truthful: the client rasterizes the sample with them).

`KernelBudget` then bounds what stays compiled: Dr.Jit can only drop its whole in-memory kernel
cache, so the budget counts the distinct (scene, integrator, shape) keys since its last flush and
flushes (and returns the memory to the system) when a new one would exceed `MAX_KERNEL_KEYS`.
Kernels still in use reload from the on-disk cache (DRJIT_CACHE_DIR) in milliseconds.
"""

from __future__ import annotations

import ctypes
import logging
import math
import threading
from dataclasses import dataclass

import numpy as np

from srssis import conventions
from srssis.camera import Camera

log = logging.getLogger(__name__)

FINE_MAX = 256  # up to here, sides snap to multiples of FINE_STEP
FINE_STEP = 16
STEPS_PER_OCTAVE = 8  # beyond FINE_MAX: m · 2^k with m in 8..16
MAX_PADDED_FOV = 170.0  # a widened fov beyond this (a very wide, tiny sample) renders unpadded
MIN_NEAR = 2.0**-20
MAX_KERNEL_KEYS = 48  # (scene, integrator, shape) keys compiled at once: ≈ 0.2 MB each here

_FAR_MAX = conventions.camera_schema()["properties"]["far"]["maximum"]


def padded_side(n: int) -> int:
    """The side a sample side of n pixels is rendered at: the next ladder value, plus one where
    the difference would be odd (so the crop is centred)."""
    if n < 1:
        raise ValueError(f"a side of {n} pixels")
    if n <= FINE_MAX:
        m = -(-n // FINE_STEP) * FINE_STEP
    else:
        step = 1 << (n.bit_length() - 1 - int(math.log2(STEPS_PER_OCTAVE)))
        m = -(-n // step) * step
    return m + ((m - n) & 1)


def snap_near(near: float) -> float:
    """The largest power of two at or below near (at least MIN_NEAR)."""
    return max(MIN_NEAR, 2.0 ** math.floor(math.log2(near)))


def snap_far(far: float) -> float:
    """The smallest power of two at or above far, within the camera schema's maximum."""
    return min(_FAR_MAX, 2.0 ** math.ceil(math.log2(far)))


@dataclass(frozen=True)
class Shape:
    """A sample of `camera` at width × height, as Mitsuba renders it: `render_camera` at
    render_width × render_height, of which rows y0.. and columns x0.. are the sample."""

    camera: Camera  # the sample's own camera: aspect width / height, near and far as rendered
    width: int
    height: int
    render_camera: Camera
    render_width: int
    render_height: int

    @property
    def x0(self) -> int:
        return (self.render_width - self.width) // 2

    @property
    def y0(self) -> int:
        return (self.render_height - self.height) // 2

    @property
    def padded(self) -> bool:
        return (self.render_width, self.render_height) != (self.width, self.height)

    def crop(self, image: np.ndarray) -> np.ndarray:
        """The sample's pixels of an (H', W', ...) image rendered at the padded size (row 0 at the top)."""
        if not self.padded:
            return image
        return np.ascontiguousarray(image[self.y0 : self.y0 + self.height, self.x0 : self.x0 + self.width])

    def key(self) -> tuple:
        """What the kernels depend on."""
        c = self.render_camera
        return (self.render_width, self.render_height, c.near, c.far)


def sample_camera(camera: Camera, width: int, height: int) -> Camera:
    """The camera a sample of `camera` at width × height says it was rendered with: the given
    view, aspect width / height, near and far snapped. Idempotent."""
    near, far = snap_near(camera.near), snap_far(camera.far)
    update = {"aspect": float(width / height), "near": near, "far": far}
    return camera.model_copy(update=update)


def shape(camera: Camera, width: int, height: int) -> Shape:
    """How a sample of `camera` at width × height is rendered (see the module's note)."""
    cam = sample_camera(camera, width, height)
    w, h = padded_side(width), padded_side(height)
    fov = math.degrees(2 * math.atan(math.tan(math.radians(cam.fov) / 2) * h / height))
    if fov > MAX_PADDED_FOV:
        w, h, fov = width, height, cam.fov
    render = cam.model_copy(update={"fov": fov, "aspect": float(w / h)})
    return Shape(cam, width, height, render, w, h)


class KernelBudget:
    """At most `max_keys` distinct kernel keys compiled at once, process-wide (Dr.Jit's cache is
    global): `use(key)` before a render; a key beyond the budget flushes every compiled kernel."""

    def __init__(self, max_keys: int = MAX_KERNEL_KEYS):
        self.max_keys = max_keys
        self.keys: set = set()
        self.flushes = 0
        self._lock = threading.Lock()

    def use(self, key) -> None:
        with self._lock:
            if key in self.keys:
                return
            if len(self.keys) >= self.max_keys:
                self.flush()
            self.keys.add(key)

    def flush(self) -> None:
        """Drops every compiled kernel from memory (the disk cache keeps them) and gives the memory back."""
        import drjit as dr

        dr.flush_kernel_cache()
        dr.flush_malloc_cache()
        _trim_heap()
        self.keys.clear()
        self.flushes += 1
        log.info("JIT kernel cache flushed (%d distinct shapes compiled)", self.max_keys)


def _trim_heap() -> None:
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


KERNELS = KernelBudget()
