"""The camera both halves share: a Three.js PerspectiveCamera state, its Mitsuba sensor, and a
NumPy projection that maps world points to pixels exactly as WebGL does."""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_serializer, model_validator

from srssis import conventions

_PROPS = conventions.camera_schema()["properties"]


def _bounds(name: str) -> dict:
    keys = {"minimum": "ge", "maximum": "le", "exclusiveMinimum": "gt", "exclusiveMaximum": "lt"}
    return {keys[k]: v for k, v in _PROPS[name].items() if k in keys}


_FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
_JITTER = _PROPS["jitter"]
_JitterFloat = Annotated[float, Field(allow_inf_nan=False, ge=_JITTER["items"]["minimum"], le=_JITTER["items"]["maximum"])]


class Camera(BaseModel):
    """The JSON form is defined by shared/camera.schema.json; bounds are read from it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    matrixWorld: Annotated[list[_FiniteFloat], Field(min_length=16, max_length=16)]
    fov: Annotated[float, Field(allow_inf_nan=False, **_bounds("fov"))]
    aspect: Annotated[float, Field(allow_inf_nan=False, **_bounds("aspect"))]
    near: Annotated[float, Field(allow_inf_nan=False, **_bounds("near"))]
    far: Annotated[float, Field(allow_inf_nan=False, **_bounds("far"))]
    jitter: Annotated[list[_JitterFloat], Field(min_length=2, max_length=2)] = [0.0, 0.0]

    @model_validator(mode="after")
    def _check_consistent(self) -> "Camera":
        if not self.far > self.near:
            raise ValueError(f"far ({self.far}) must be greater than near ({self.near})")
        m = self.matrix
        if not np.allclose(m[3], [0, 0, 0, 1], atol=1e-6):
            raise ValueError("matrixWorld must be affine: its last row must be (0, 0, 0, 1)")
        r = m[:3, :3]
        if not np.allclose(r.T @ r, np.eye(3), atol=1e-4) or np.linalg.det(r) < 0:
            raise ValueError("matrixWorld's rotation must be orthonormal and right-handed (no scale or shear)")
        return self

    @model_serializer(mode="wrap")
    def _without_zero_jitter(self, handler):
        """An unjittered camera's JSON is what it was before jitter existed (the references' cache keys)."""
        data = handler(self)
        if not self.jittered:
            data.pop("jitter", None)
        return data

    @property
    def matrix(self) -> np.ndarray:
        """matrixWorld as a 4x4 row-major NumPy matrix (world from camera)."""
        return np.asarray(self.matrixWorld, dtype=np.float64).reshape(4, 4).T

    @property
    def position(self) -> np.ndarray:
        return self.matrix[:3, 3]

    @property
    def forward(self) -> np.ndarray:
        """Unit view direction in world space (the camera's local -Z)."""
        return -self.matrix[:3, 2]

    def with_aspect(self, aspect: float) -> "Camera":
        return self.model_copy(update={"aspect": float(aspect)})

    def with_jitter(self, jitter) -> "Camera":
        """This camera with its sample grid offset by `jitter` texels (x right, y up)."""
        return Camera(**{**self.model_dump(), "jitter": [float(jitter[0]), float(jitter[1])]})

    @property
    def jittered(self) -> bool:
        return self.jitter[0] != 0.0 or self.jitter[1] != 0.0

    @classmethod
    def look_at(cls, eye, target, up=(0.0, 1.0, 0.0), fov=60.0, aspect=1.0, near=0.05, far=100.0, roll_deg=0.0) -> "Camera":
        m = look_at_matrix(eye, target, up, roll_deg)
        return cls(matrixWorld=m.T.ravel().tolist(), fov=fov, aspect=aspect, near=near, far=far)


def look_at_matrix(eye, target, up=(0.0, 1.0, 0.0), roll_deg: float = 0.0) -> np.ndarray:
    """World-from-camera 4x4 (row-major) of a camera at eye looking at target, Three.js style
    (local -Z toward the target, local +Y as close to up as possible), rolled about its view axis."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    z = eye - target
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: up is parallel to the view direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    x, y = c * x + s * y, -s * x + c * y
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m


def projection_matrix(cam: Camera, width: int | None = None, height: int | None = None) -> np.ndarray:
    """Three.js PerspectiveCamera.projectionMatrix (zoom 1), row-major; a jittered camera's is offset
    by its jitter (setViewOffset), which needs the image's size in pixels."""
    top = cam.near * math.tan(math.radians(cam.fov) / 2)
    right = top * cam.aspect
    n, f = cam.near, cam.far
    m = np.array(
        [
            [n / right, 0, 0, 0],
            [0, n / top, 0, 0],
            [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
            [0, 0, -1, 0],
        ]
    )
    if cam.jittered:
        if width is None or height is None:
            raise ValueError("a jittered camera's projection needs the image size")
        m[0, 2], m[1, 2] = 2 * cam.jitter[0] / width, 2 * cam.jitter[1] / height
    return m


def project(cam: Camera, points, width: int, height: int) -> np.ndarray:
    """World points (..., 3) → WebGL window coordinates (..., 3): x, y in pixels with the origin at
    the framebuffer's bottom-left corner (gl_FragCoord convention, pixel centres at +0.5) and z the
    default depth range [0, 1]. Uses cam.aspect as given, as Three.js does."""
    p = np.asarray(points, dtype=np.float64)
    view = np.linalg.inv(cam.matrix)
    h = np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1)
    clip = h @ (projection_matrix(cam, width, height) @ view).T
    ndc = clip[..., :3] / clip[..., 3:4]
    return np.stack([(ndc[..., 0] + 1) * width / 2, (ndc[..., 1] + 1) * height / 2, (ndc[..., 2] + 1) / 2], axis=-1)


def window_to_image(xy, height: int) -> np.ndarray:
    """WebGL window coordinates → image coordinates (x right, y down from the top row, as Mitsuba's
    film and PNG files store them)."""
    xy = np.asarray(xy, dtype=np.float64)
    return np.stack([xy[..., 0], height - xy[..., 1]], axis=-1)


def view_depth(cam: Camera, points) -> np.ndarray:
    """View-space depth: distance along the camera's forward axis, in metres."""
    return (np.asarray(points, dtype=np.float64) - cam.position) @ cam.forward


def mitsuba_to_world(cam: Camera) -> np.ndarray:
    """Mitsuba looks down +Z with +X to the image's left: to_world = matrixWorld · diag(−1, 1, −1, 1)."""
    return cam.matrix @ np.diag([-1.0, 1.0, -1.0, 1.0])


def horizontal_fov(cam: Camera, width: int, height: int) -> float:
    """Mitsuba exposes only x_fov through traverse: the horizontal fov for this film."""
    return math.degrees(2 * math.atan(math.tan(math.radians(cam.fov) / 2) * width / height))


def sensor_dict(cam: Camera, width: int, height: int) -> dict:
    import mitsuba as mi

    return {
        "type": "perspective",
        "fov": cam.fov,
        "fov_axis": "y",
        "near_clip": cam.near,
        "far_clip": cam.far,
        "to_world": mi.ScalarTransform4f(mitsuba_to_world(cam).tolist()),
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
            "sample_border": False,
        },
    }


def update_sensor(params, cam: Camera, width: int, height: int, prefix: str = "sensor.") -> None:
    """Move an existing sensor to cam without reloading the scene: params is mi.traverse of the
    scene (prefix "sensor.") or of the sensor itself (prefix "")."""
    import mitsuba as mi

    params[prefix + "to_world"] = mi.Transform4f(mitsuba_to_world(cam).tolist())
    params[prefix + "x_fov"] = horizontal_fov(cam, width, height)
    params[prefix + "near_clip"] = cam.near
    params[prefix + "far_clip"] = cam.far
    params.update()
