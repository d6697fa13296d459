"""A scene's bench camera path (glTF extras, see srssis.scene.builders.gltf_builder.set_camera_path) as
camera states at a display frame rate."""

from __future__ import annotations

import numpy as np

from srssis.camera import Camera
from srssis.scene.gltf import Scene


def _blend_rotation(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """Rotation between a and b: the nearest rotation to their linear blend (SVD), which for the
    small steps between keyframes is indistinguishable from a slerp."""
    u, _, vt = np.linalg.svd((1 - t) * a + t * b)
    r = u @ vt
    return r if np.linalg.det(r) > 0 else u @ np.diag([1, 1, -1]) @ vt


def path_cameras(scene: Scene, name: str = "bench", fps: float = 30.0) -> list[Camera]:
    spec = scene.camera_paths[name]
    return keyframe_cameras([Camera(**k) for k in spec["keyframes"]], fps, spec.get("seconds_per_segment", 1.0))


def keyframe_cameras(keys: list[Camera], fps: float, seconds_per_segment: float) -> list[Camera]:
    """Camera states at fps from keyframe to keyframe, seconds_per_segment each."""
    steps = max(1, int(round(seconds_per_segment * fps)))
    cams = []
    for a, b in zip(keys, keys[1:]):
        for i in range(steps):
            t = i / steps
            m = np.eye(4)
            m[:3, :3] = _blend_rotation(a.matrix[:3, :3], b.matrix[:3, :3], t)
            m[:3, 3] = (1 - t) * a.position + t * b.position
            cams.append(a.model_copy(update={"matrixWorld": m.T.ravel().tolist(), "fov": (1 - t) * a.fov + t * b.fov}))
    cams.append(keys[-1])
    return cams


def bench_path(scene: Scene, poses: dict[str, Camera], fps: float = 30.0, seconds: float = 4.0) -> list[Camera]:
    """`seconds` of the scene's bench path at fps; a scene without one goes from pose to pose (one
    second each), and a single pose is dollied 0.5 m sideways and back."""
    if "bench" in scene.camera_paths:
        cams = path_cameras(scene, "bench", fps)
    else:
        keys = list(poses.values())
        if len(keys) == 1:
            m = keys[0].matrix.copy()
            m[:3, 3] += 0.5 * m[:3, 0]
            keys = [keys[0], keys[0].model_copy(update={"matrixWorld": m.T.ravel().tolist()}), keys[0]]
        cams = keyframe_cameras(keys, fps, 1.0)
    frames = max(2, int(round(seconds * fps)))
    while len(cams) < frames:  # a short path is run back and forth
        cams = cams + cams[::-1][1:]
    return cams[:frames]
