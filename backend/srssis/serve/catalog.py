"""The scenes this server offers: the built-ins plus, optionally, one user file (by its stem)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from srssis import SrssisError
from srssis.scene import registry


class UnknownScene(SrssisError):
    """A scene name the catalog does not have (HTTP 404)."""


class SceneCatalog:
    def __init__(self, default_scene: str):
        self.extra: dict[str, Path] = {}
        if default_scene in registry.BUILTIN:
            self.default = default_scene
        else:
            path = registry.resolve(default_scene)
            self.default = path.stem
            self.extra[path.stem] = path
        self.path(self.default)  # fail at start-up, not on the first request, if it cannot load

    def names(self) -> list[str]:
        return [*registry.BUILTIN, *self.extra]

    def path(self, name: str) -> Path:
        """The scene's file (a built-in is generated on first use); UnknownScene if there is none."""
        if name in self.extra:
            return self.extra[name]
        if name not in registry.BUILTIN:
            raise UnknownScene(f"unknown scene {name!r}; known: {', '.join(self.names())}")
        return registry.builtin_path(name)

    def summary(self, name: str) -> dict:
        return {"name": name, "default": name == self.default, "url": f"/scenes/{name}.glb",
                "description": registry.describe(name) if name in registry.BUILTIN else str(self.extra[name].name),
                "poses": list(registry.builtin_poses(name)) if name in registry.BUILTIN else None}

    def details(self, name: str) -> dict:
        path = self.path(name)
        return {**self.summary(name), **scene_facts(path)}


@lru_cache(maxsize=16)
def scene_facts(path: Path) -> dict:
    """What the scene file holds, as the server loaded it."""
    from srssis.scene.gltf import load_gltf

    scene = load_gltf(path)
    return {
        "triangles": scene.triangle_count,
        "meshes": len(scene.meshes),
        "lights": [{"name": l.name, "type": l.kind} for l in scene.lights],
        "emissive_materials": [m.name for m in scene.materials if m.is_emissive],
        "environment": scene.environment["type"] if scene.environment else None,
        "poses": {name: cam.model_dump() for name, cam in scene.poses.items()},
        "camera_paths": list(scene.camera_paths),
        "warnings": scene.warnings,
    }
