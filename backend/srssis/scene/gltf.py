"""glTF 2.0 / GLB → a renderer-neutral scene of NumPy arrays (world-space meshes, Lambertian
materials, punctual lights, an optional environment, and the file's cameras as named poses).

The container is read by srssis.scene.gltf_reader, materials and the environment by
srssis.scene.materials; this module walks the node tree into meshes, lights and poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pygltflib

from srssis.camera import Camera
from srssis.scene.gltf_reader import GltfError, GltfReader
from srssis.scene.materials import Material, read_environment, read_material
from srssis.scene.poses import pick_pose

TRIANGLES = 4


@dataclass
class Mesh:
    name: str
    positions: np.ndarray  # (N, 3) float32, world space
    normals: np.ndarray  # (N, 3) float32, world space, unit length
    uvs: np.ndarray | None  # (N, 2) float32
    indices: np.ndarray  # (M, 3) uint32, counter-clockwise
    material: int


@dataclass
class Light:
    kind: str  # "point" | "spot" | "directional"
    name: str
    color: np.ndarray  # linear RGB times intensity (cd for point/spot, lux for directional)
    position: np.ndarray
    direction: np.ndarray  # unit, world space (spot, directional)
    inner_cone: float = 0.0  # radians
    outer_cone: float = math.pi / 4


@dataclass
class Scene:
    path: Path
    meshes: list[Mesh]
    materials: list[Material]
    lights: list[Light]
    environment: dict | None  # {"type": "constant", "radiance": rgb} | {"type": "image", "data": HxWx3, "strength"}
    poses: dict[str, Camera]
    camera_paths: dict[str, dict]
    warnings: list[str]

    @property
    def triangle_count(self) -> int:
        return sum(len(m.indices) for m in self.meshes)

    def pose(self, name: str) -> Camera:
        """The named pose; SrssisError where the scene has none of that name."""
        return pick_pose(self.poses, name, f"scene {self.path.name}")


def _local_matrix(node: pygltflib.Node) -> np.ndarray:
    if node.matrix:
        return np.asarray(node.matrix, np.float64).reshape(4, 4).T
    t = np.asarray(node.translation or [0, 0, 0], np.float64)
    x, y, z, w = node.rotation or [0, 0, 0, 1]
    s = np.asarray(node.scale or [1, 1, 1], np.float64)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = t
    return m


def _flat_mesh(positions, uvs, tris):
    """glTF: a primitive without normals is flat shaded, so its vertices are split per face."""
    p = positions[tris.ravel()]
    n = np.cross(p[1::3] - p[0::3], p[2::3] - p[0::3])
    n = np.repeat(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20), 3, axis=0)
    uv = uvs[tris.ravel()] if uvs is not None else None
    return p, n, uv, np.arange(len(p), dtype=np.uint32).reshape(-1, 3)


def _primitive(reader: GltfReader, prim, world: np.ndarray, name: str) -> Mesh | None:
    mode = TRIANGLES if prim.mode is None else prim.mode
    if mode != TRIANGLES:
        reader.warn(f"primitive mode {mode} (not TRIANGLES) is skipped")
        return None
    attrs = prim.attributes
    if attrs.POSITION is None:
        reader.fail(f"mesh {name!r} has a primitive without POSITION")
    pos = reader.accessor(attrs.POSITION).astype(np.float64)
    if pos.shape[1] != 3:
        reader.fail(f"mesh {name!r}: POSITION must be VEC3")
    n = len(pos)
    tris = reader.accessor(prim.indices).astype(np.int64).ravel() if prim.indices is not None else np.arange(n)
    if len(tris) % 3:
        reader.fail(f"mesh {name!r}: index count {len(tris)} is not a multiple of 3")
    if len(tris) and (tris.min() < 0 or tris.max() >= n):
        reader.fail(f"mesh {name!r}: an index points past its {n} vertices")
    tris = tris.reshape(-1, 3)
    uvs = reader.accessor(attrs.TEXCOORD_0).astype(np.float32) if attrs.TEXCOORD_0 is not None else None
    if uvs is not None and len(uvs) != n:
        reader.fail(f"mesh {name!r}: TEXCOORD_0 and POSITION counts differ")
    if attrs.NORMAL is not None:
        normals = reader.accessor(attrs.NORMAL).astype(np.float64)
        if normals.shape != pos.shape:
            reader.fail(f"mesh {name!r}: NORMAL and POSITION counts differ")
    else:
        pos, normals, uvs, tris = _flat_mesh(pos, uvs, tris)
    if not (np.isfinite(pos).all() and np.isfinite(normals).all()):
        reader.fail(f"mesh {name!r} has NaN or infinite vertex data")
    pos_w = pos @ world[:3, :3].T + world[:3, 3]
    normal_matrix = np.linalg.inv(world[:3, :3]).T
    nrm_w = normals @ normal_matrix.T
    nrm_w /= np.maximum(np.linalg.norm(nrm_w, axis=1, keepdims=True), 1e-20)
    if np.linalg.det(world[:3, :3]) < 0:  # a mirroring transform flips the winding
        tris = tris[:, ::-1]
    material = prim.material if prim.material is not None else -1
    return Mesh(name, pos_w.astype(np.float32), nrm_w.astype(np.float32), uvs, tris.astype(np.uint32), material)


def _light(reader: GltfReader, index: int, world: np.ndarray, node_name: str) -> Light | None:
    lights = ((reader.gltf.extensions or {}).get("KHR_lights_punctual") or {}).get("lights") or []
    if not 0 <= index < len(lights):
        reader.fail(f"node {node_name!r} references light {index}, which does not exist")
    spec = lights[index]
    kind = spec.get("type")
    if kind not in ("point", "spot", "directional"):
        reader.fail(f"light {index} has unknown type {kind!r}")
    if spec.get("range") is not None:
        reader.warn("light range is ignored (lights fall off with the inverse square law)")
    color = np.asarray(spec.get("color", [1, 1, 1]), np.float32) * float(spec.get("intensity", 1.0))
    direction = -world[:3, 2] / max(np.linalg.norm(world[:3, 2]), 1e-20)
    spot = spec.get("spot") or {}
    return Light(
        kind=kind,
        name=spec.get("name") or node_name,
        color=color,
        position=world[:3, 3].astype(np.float32),
        direction=direction.astype(np.float32),
        inner_cone=float(spot.get("innerConeAngle", 0.0)),
        outer_cone=float(spot.get("outerConeAngle", math.pi / 4)),
    )


def _pose(reader: GltfReader, index: int, world: np.ndarray) -> Camera | None:
    cam = reader.gltf.cameras[index]
    if cam.type != "perspective" or cam.perspective is None:
        reader.warn(f"camera {cam.name or index} is not perspective; not used as a pose")
        return None
    p = cam.perspective
    m = world.copy()
    m[:3, :3] /= np.linalg.norm(m[:3, :3], axis=0, keepdims=True)  # a pose has no scale
    try:
        return Camera(
            matrixWorld=m.T.ravel().tolist(),
            fov=math.degrees(p.yfov),
            aspect=p.aspectRatio or 1.0,
            near=p.znear,
            far=p.zfar or 1000.0,
        )
    except ValueError as exc:
        reader.warn(f"camera {cam.name or index} is not a usable pose ({exc.__class__.__name__})")
        return None


def load_gltf(path: str | Path) -> Scene:
    """Read a glTF 2.0 / GLB file into world-space arrays. Raises GltfError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise GltfError(f"{path}: no such file")
    reader = GltfReader(path)
    reader.check_extensions()
    g = reader.gltf
    materials = [read_material(reader, i) for i in range(len(g.materials or []))]
    meshes, lights, poses = [], [], {}
    scene_index = g.scene if g.scene is not None else 0
    if not g.scenes or not 0 <= scene_index < len(g.scenes):
        reader.fail("the file has no scene to render")
    stack = [(n, np.eye(4)) for n in g.scenes[scene_index].nodes or []]
    visited = set()
    while stack:
        index, parent = stack.pop()
        if not 0 <= index < len(g.nodes) or index in visited:
            reader.fail(f"node {index} does not exist or is part of a cycle")
        visited.add(index)
        node = g.nodes[index]
        world = parent @ _local_matrix(node)
        name = node.name or f"node{index}"
        if node.mesh is not None:
            if not 0 <= node.mesh < len(g.meshes):
                reader.fail(f"node {name!r} references mesh {node.mesh}, which does not exist")
            for prim in g.meshes[node.mesh].primitives:
                mesh = _primitive(reader, prim, world, g.meshes[node.mesh].name or name)
                if mesh is not None and len(mesh.indices):
                    if mesh.material >= len(materials):
                        reader.fail(f"mesh {mesh.name!r} references material {mesh.material}, which does not exist")
                    meshes.append(mesh)
        light_ref = (node.extensions or {}).get("KHR_lights_punctual")
        if light_ref is not None:
            light = _light(reader, int(light_ref.get("light", -1)), world, name)
            lights.append(light)
        if node.camera is not None:
            if not 0 <= node.camera < len(g.cameras):
                reader.fail(f"node {name!r} references camera {node.camera}, which does not exist")
            pose = _pose(reader, node.camera, world)
            if pose is not None:
                poses[node.name or g.cameras[node.camera].name or f"camera{node.camera}"] = pose
        stack.extend((c, world) for c in reversed(node.children or []))
    if any(m.material < 0 for m in meshes):
        materials.append(Material(name="default", base_color=np.ones(3, np.float32)))
        for m in meshes:
            if m.material < 0:
                m.material = len(materials) - 1
    if not meshes:
        reader.fail("the scene has no triangle meshes")
    extras = (g.scenes[scene_index].extras or {}).get("srssis") or {}
    return Scene(
        path=path,
        meshes=meshes,
        materials=materials,
        lights=lights,
        environment=read_environment(reader, extras.get("environment")),
        poses=poses,
        camera_paths=extras.get("camera_paths") or {},
        warnings=reader.warnings,
    )
