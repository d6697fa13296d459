"""Named camera poses: read from a JSON file (`srssis render --camera`, `srssis bench --poses`),
made from a look-at, and picked by name (a scene's poses, a file's)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping

from pydantic import ValidationError

from srssis import SrssisError
from srssis.camera import Camera


def look_at_pose(spec: Mapping, aspect: float = 1.0, near: float = 0.05, far: float = 100.0) -> Camera:
    """A camera from a look-at {"eye", "target", "fov"[, "up", "near", "far", "roll" (degrees)]}."""
    return Camera.look_at(
        spec["eye"],
        spec["target"],
        spec.get("up", (0, 1, 0)),
        fov=spec["fov"],
        aspect=aspect,
        near=spec.get("near", near),
        far=spec.get("far", far),
        roll_deg=spec.get("roll", 0.0),
    )


def _why(exc: Exception) -> str:
    if isinstance(exc, ValidationError):
        first = exc.errors()[0]
        return f"{'.'.join(str(p) for p in first['loc']) or 'camera'}: {first['msg']}"
    if isinstance(exc, KeyError):
        return f"missing {exc}"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _camera(spec) -> Camera:
    if isinstance(spec, dict) and "eye" in spec:
        return look_at_pose(spec)
    return Camera.model_validate(spec)


def load_poses(path: Path | str) -> dict[str, Camera]:
    """Named cameras from a JSON file: one camera state (a single pose, named after the file),
    {"poses": {name: camera}} or {name: camera}, where a camera is a camera state
    (shared/camera.schema.json) or a look-at (look_at_pose). Raises SrssisError naming the file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SrssisError(f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SrssisError(f"{path}: not valid JSON ({exc})") from None
    if isinstance(data, dict) and "matrixWorld" in data:
        try:
            return {path.stem: Camera.model_validate(data)}
        except ValidationError as exc:
            raise SrssisError(f"{path}: invalid camera ({_why(exc)})") from None
    named = data.get("poses", data) if isinstance(data, dict) else None
    if not isinstance(named, dict) or not named:
        raise SrssisError(f"{path}: expected a camera state or an object of named cameras")
    poses = {}
    for name, spec in named.items():
        try:
            poses[name] = _camera(spec)
        except (ValidationError, KeyError, TypeError, ValueError) as exc:
            raise SrssisError(f"{path}: pose {name!r} is not a camera ({_why(exc)})") from None
    return poses


def pick_pose(poses: Mapping[str, Camera], name: str, where: str) -> Camera:
    """The pose called `name` of `where` (a scene, a file: named in the error where it has none)."""
    if name not in poses:
        raise SrssisError(f"{where} has no pose {name!r} (has: {', '.join(poses) or 'none'})")
    return poses[name]
