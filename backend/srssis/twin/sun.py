"""NumPy twin of the sun the client draws (web/shaders/sun.glsl, web/passes/SunShadowPass.js).

Where a sample leaves its directional light's direct light to the client (srssis.render.sun), the
SR pass adds I_sun = E cos V / π per display pixel, cos = max(0, n · toward), n the fragment's
camera-facing normal, V its visibility from a shadow map (four compares at the pixel's quarter
points, each filtered over 2 × 2 texels). The twin takes V as given: ray-traced (Mitsuba's
ray_test: srssis.render.sun.visibility), the truth the shadow map approximates, so a test of the
two measures the map's error (its resolution, its offset off the surface) and the maths at once.
"""

from __future__ import annotations

import math

import numpy as np


def sun_of(scene) -> tuple[np.ndarray, np.ndarray] | None:
    """(toward the light (unit), E / π (linear RGB)) of the scene's (srssis.scene.gltf.Scene) first
    directional light, as SunShadowPass reads it from three.js's; None without one."""
    for light in scene.lights:
        if light.kind == "directional":
            d = np.asarray(light.direction, np.float64)
            return -d / np.linalg.norm(d), np.asarray(light.color, np.float64) / math.pi
    return None


def sun_light(normal: np.ndarray, visibility: np.ndarray, toward: np.ndarray, irradiance: np.ndarray) -> np.ndarray:
    """E cos V / π per pixel: normals (H, W, 3), visibility (H, W) in [0, 1], toward (3,), irradiance
    E / π (3,) -> (H, W, 3)."""
    cos = np.maximum((np.asarray(normal, np.float64) * toward).sum(-1), 0.0)
    return (cos * np.asarray(visibility, np.float64))[..., None] * np.asarray(irradiance, np.float64)


__all__ = ["sun_light", "sun_of"]
