"""glTF 2.0 / GLB → a renderer-neutral scene of NumPy arrays (world-space meshes, Lambertian
materials, punctual lights, an optional environment, and the file's cameras as named poses).

pygltflib parses the container; this module only decodes accessors and images into arrays.
"""

from __future__ import annotations

import base64
import io
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pygltflib
from PIL import Image

from srssis import SrssisError
from srssis.camera import Camera

log = logging.getLogger(__name__)

SUPPORTED_EXTENSIONS = {"KHR_lights_punctual", "KHR_materials_emissive_strength"}
# Extensions whose absence only changes appearance: ignoring them is a warning, not an error.
IGNORABLE_EXTENSIONS = {
    "KHR_texture_transform", "KHR_materials_specular", "KHR_materials_ior", "KHR_materials_clearcoat",
    "KHR_materials_sheen", "KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_unlit",
    "KHR_materials_variants", "KHR_mesh_quantization", "KHR_materials_iridescence", "KHR_materials_anisotropy",
    "KHR_materials_dispersion", "KHR_texture_webp", "EXT_texture_webp",
}

_COMPONENT_DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_WRAP_MODES = {10497: "repeat", 33071: "clamp", 33648: "mirror"}
TRIANGLES = 4
MAX_ACCESSOR_COUNT = 1 << 27  # a zero-filled accessor has no data to bound its size


@dataclass
class Texture:
    """Linear RGB float32 (H, W, 3); row 0 is UV v = 0, as glTF stores it."""

    data: np.ndarray
    wrap: str = "repeat"


@dataclass
class Material:
    name: str
    base_color: np.ndarray  # linear RGB factor
    base_color_texture: Texture | None = None  # already multiplied by base_color
    emissive: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))  # includes strength
    emissive_texture: Texture | None = None  # already multiplied by emissive

    @property
    def is_emissive(self) -> bool:
        return bool(np.any(self.emissive > 0))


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


class GltfError(SrssisError):
    pass


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


class _Reader:
    def __init__(self, path: Path):
        self.path = path
        self.warnings: list[str] = []
        try:
            self.gltf = pygltflib.GLTF2().load(str(path))
        except Exception as exc:  # pygltflib raises whatever its parser hit
            raise GltfError(f"{path}: not a valid glTF 2.0 / GLB file ({type(exc).__name__}: {exc})") from None
        if self.gltf is None:
            raise GltfError(f"{path}: not a valid glTF 2.0 / GLB file")
        version = (self.gltf.asset.version if self.gltf.asset else None) or ""
        if not version.startswith("2."):
            raise GltfError(f"{path}: glTF asset version {version!r} is not 2.x")
        self._buffers: dict[int, bytes] = {}
        self._images: dict[int, np.ndarray] = {}

    def fail(self, message: str):
        raise GltfError(f"{self.path}: {message}")

    def warn(self, message: str):
        if message not in self.warnings:
            self.warnings.append(message)
            log.warning("%s: %s", self.path.name, message)

    # --- extensions -----------------------------------------------------------------------------
    def check_extensions(self):
        for ext in self.gltf.extensionsRequired or []:
            if ext not in SUPPORTED_EXTENSIONS:
                self.fail(f"requires extension {ext}, which this loader does not support")
        for ext in self.gltf.extensionsUsed or []:
            if ext not in SUPPORTED_EXTENSIONS:
                self.warn(f"ignoring unsupported optional extension {ext}")

    # --- binary data ----------------------------------------------------------------------------
    def buffer(self, index: int) -> bytes:
        if index not in self._buffers:
            if not 0 <= index < len(self.gltf.buffers):
                self.fail(f"buffer {index} does not exist")
            buf = self.gltf.buffers[index]
            self._buffers[index] = self._uri_bytes(buf.uri) if buf.uri else (self.gltf.binary_blob() or b"")
            if len(self._buffers[index]) < buf.byteLength:
                self.fail(f"buffer {index} holds {len(self._buffers[index])} bytes, fewer than its byteLength {buf.byteLength}")
        return self._buffers[index]

    def _uri_bytes(self, uri: str) -> bytes:
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1])
            except Exception:
                self.fail("a data: URI is not valid base64")
        target = (self.path.parent / uri).resolve()
        if not target.is_file():
            self.fail(f"external resource {uri!r} not found beside the file")
        return target.read_bytes()

    def buffer_view(self, index: int) -> tuple[bytes, int, int | None]:
        if index is None or not 0 <= index < len(self.gltf.bufferViews):
            self.fail(f"bufferView {index} does not exist")
        view = self.gltf.bufferViews[index]
        data = self.buffer(view.buffer)
        start, length = view.byteOffset or 0, view.byteLength
        if start + length > len(data):
            self.fail(f"bufferView {index} runs past the end of its buffer")
        return data[start : start + length], length, view.byteStride

    def accessor(self, index: int) -> np.ndarray:
        if index is None or not 0 <= index < len(self.gltf.accessors):
            self.fail(f"accessor {index} does not exist")
        acc = self.gltf.accessors[index]
        if acc.componentType not in _COMPONENT_DTYPES or acc.type not in _TYPE_SIZES:
            self.fail(f"accessor {index} has an invalid componentType/type ({acc.componentType}, {acc.type})")
        dtype = np.dtype(_COMPONENT_DTYPES[acc.componentType]).newbyteorder("<")
        width = _TYPE_SIZES[acc.type]
        if not 0 <= (acc.count or 0) <= MAX_ACCESSOR_COUNT:
            self.fail(f"accessor {index} has an implausible count {acc.count}")
        if acc.bufferView is None:
            out = np.zeros((acc.count, width), dtype)
        else:
            data, length, stride = self.buffer_view(acc.bufferView)
            elem = dtype.itemsize * width
            stride = stride or elem
            offset = acc.byteOffset or 0
            if acc.count and offset + stride * (acc.count - 1) + elem > length:
                self.fail(f"accessor {index} reads past the end of bufferView {acc.bufferView}")
            raw = np.frombuffer(data, np.uint8, count=stride * (acc.count - 1) + elem if acc.count else 0, offset=offset)
            rows = np.lib.stride_tricks.as_strided(raw, shape=(acc.count, elem), strides=(stride, 1))
            out = np.ascontiguousarray(rows).view(dtype).reshape(acc.count, width).copy()
        if acc.sparse is not None:
            out = self._apply_sparse(acc, out, dtype, width)
        if acc.normalized and dtype.kind in "iu":
            out = np.maximum(out.astype(np.float32) / np.iinfo(dtype).max, -1.0)
        return out

    def _apply_sparse(self, acc, out, dtype, width):
        sp = acc.sparse
        idx_dtype = np.dtype(_COMPONENT_DTYPES[sp.indices.componentType]).newbyteorder("<")
        idx_data, _, _ = self.buffer_view(sp.indices.bufferView)
        idx = np.frombuffer(idx_data, idx_dtype, count=sp.count, offset=sp.indices.byteOffset or 0)
        val_data, _, _ = self.buffer_view(sp.values.bufferView)
        vals = np.frombuffer(val_data, dtype, count=sp.count * width, offset=sp.values.byteOffset or 0)
        if idx.size and idx.max() >= len(out):
            self.fail("a sparse accessor indexes past its count")
        out = out.copy()
        out[idx] = vals.reshape(sp.count, width)
        return out

    def image(self, index: int) -> np.ndarray:
        """sRGB-encoded uint8 RGB (H, W, 3)."""
        if index not in self._images:
            if not 0 <= index < len(self.gltf.images):
                self.fail(f"image {index} does not exist")
            img = self.gltf.images[index]
            raw = self.buffer_view(img.bufferView)[0] if img.bufferView is not None else self._uri_bytes(img.uri or "")
            try:
                pil = Image.open(io.BytesIO(raw))
                if pil.mode in ("RGBA", "LA") or "transparency" in pil.info:
                    self.warn("texture alpha is ignored (all surfaces are opaque)")
                self._images[index] = np.asarray(pil.convert("RGB"))
            except Exception as exc:
                self.fail(f"image {index} cannot be decoded ({exc})")
        return self._images[index]

    # --- materials ------------------------------------------------------------------------------
    def texture(self, info, factor: np.ndarray) -> Texture | None:
        if info is None:
            return None
        if not 0 <= info.index < len(self.gltf.textures or []):
            self.fail(f"texture {info.index} does not exist")
        if getattr(info, "texCoord", 0):
            self.warn("only TEXCOORD_0 is used for textures")
        if (info.extensions or {}).get("KHR_texture_transform"):
            self.warn("ignoring KHR_texture_transform")
        tex = self.gltf.textures[info.index]
        if tex.source is None:
            self.warn(f"texture {info.index} has no image source it can use; ignored")
            return None
        wrap = "repeat"
        if tex.sampler is not None and 0 <= tex.sampler < len(self.gltf.samplers):
            s = self.gltf.samplers[tex.sampler]
            ws, wt = _WRAP_MODES.get(s.wrapS or 10497, "repeat"), _WRAP_MODES.get(s.wrapT or 10497, "repeat")
            if ws != wt:
                self.warn("different wrapS and wrapT: using wrapS for both")
            wrap = ws
        linear = srgb_to_linear(self.image(tex.source).astype(np.float32) / 255.0)
        return Texture(data=(linear * factor[None, None, :]).astype(np.float32), wrap=wrap)

    def material(self, index: int) -> Material:
        m = self.gltf.materials[index]
        pbr = m.pbrMetallicRoughness or pygltflib.PbrMetallicRoughness()
        factor = np.asarray((pbr.baseColorFactor or [1, 1, 1, 1])[:3], np.float32)
        if pbr.metallicRoughnessTexture is not None or (pbr.metallicFactor or 0) > 0:
            self.warn("metallic/roughness are ignored: every surface is rendered as Lambertian diffuse")
        if m.alphaMode not in (None, "OPAQUE"):
            self.warn(f"alphaMode {m.alphaMode} is ignored (all surfaces are opaque)")
        if m.normalTexture is not None:
            self.warn("normal maps are ignored")
        strength = float(((m.extensions or {}).get("KHR_materials_emissive_strength") or {}).get("emissiveStrength", 1.0))
        emissive = np.asarray(m.emissiveFactor or [0, 0, 0], np.float32) * strength
        emissive_tex = self.texture(m.emissiveTexture, emissive) if np.any(emissive > 0) else None
        return Material(
            name=m.name or f"material{index}",
            base_color=factor,
            base_color_texture=self.texture(pbr.baseColorTexture, factor),
            emissive=emissive,
            emissive_texture=emissive_tex,
        )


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


def _primitive(reader: _Reader, prim, world: np.ndarray, name: str) -> Mesh | None:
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


def _light(reader: _Reader, index: int, world: np.ndarray, node_name: str) -> Light | None:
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


def _pose(reader: _Reader, index: int, world: np.ndarray) -> Camera | None:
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


def _environment(reader: _Reader, spec: dict | None) -> dict | None:
    if not spec:
        return None
    strength = float(spec.get("strength", 1.0))
    if spec.get("type") == "constant":
        return {"type": "constant", "radiance": np.asarray(spec.get("color", [1, 1, 1]), np.float32) * strength}
    if spec.get("type") == "image":
        data = srgb_to_linear(reader.image(int(spec["image"])).astype(np.float32) / 255.0)
        return {"type": "image", "data": data, "strength": strength}
    reader.warn(f"unknown environment type {spec.get('type')!r}; ignored")
    return None


def load_gltf(path: str | Path) -> Scene:
    """Read a glTF 2.0 / GLB file into world-space arrays. Raises GltfError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise GltfError(f"{path}: no such file")
    reader = _Reader(path)
    reader.check_extensions()
    g = reader.gltf
    materials = [reader.material(i) for i in range(len(g.materials or []))]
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
        environment=_environment(reader, extras.get("environment")),
        poses=poses,
        camera_paths=extras.get("camera_paths") or {},
        warnings=reader.warnings,
    )
