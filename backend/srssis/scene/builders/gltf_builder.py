"""A minimal GLB writer on top of pygltflib for the procedurally generated built-in scenes.

Everything lives in one binary buffer; each call appends to it and returns the index the glTF
document uses for the new object. Identical geometry passed to add_mesh more than once (the
billiard balls, the columns of a colonnade) is stored once and its accessors shared between meshes
(plain glTF instancing, unless share_geometry=False), so a scene's rendered triangle count can be
much larger than its file.
"""

from __future__ import annotations

import hashlib
import io
import math
from collections.abc import Iterable, Mapping

import numpy as np
import pygltflib as g
from PIL import Image as PILImage

from srssis.camera import look_at_matrix

_WRAP = {"repeat": g.REPEAT, "clamp": g.CLAMP_TO_EDGE, "mirror": g.MIRRORED_REPEAT}
_LIGHTS = "KHR_lights_punctual"
_EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"


def column_major(matrix) -> list[float]:
    """A 4x4 row-major matrix as the 16 column-major floats glTF and Three.js store."""
    return [float(v) for v in np.asarray(matrix, dtype=np.float64).reshape(4, 4).T.ravel()]


def pose_matrix(pose: Mapping) -> np.ndarray:
    """World-from-camera matrix of a scene pose dict (eye, target, up, fov, roll)."""
    return look_at_matrix(pose["eye"], pose["target"], pose.get("up", (0.0, 1.0, 0.0)), pose.get("roll", 0.0))


def _floats(values) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    if n == 0:
        raise ValueError("direction must be non-zero")
    return v / n


def _light_matrix(position, direction) -> np.ndarray:
    """Node transform whose local -Z points along direction (the glTF light convention)."""
    d = _unit(direction)
    up = (0.0, 1.0, 0.0) if abs(d[1]) < 0.999 else (0.0, 0.0, -1.0)
    p = np.asarray(position, dtype=np.float64)
    return look_at_matrix(p, p + d, up)


class GltfBuilder:
    """Accumulates one glTF scene (scene 0, every node a root of it) and writes it as GLB."""

    def __init__(self, share_geometry: bool = True) -> None:
        self.share_geometry = share_geometry
        self.gltf = g.GLTF2(asset=g.Asset(version="2.0", generator="srssis procedural scenes"))
        self.gltf.scenes = [g.Scene(name="scene", nodes=[])]
        self.gltf.scene = 0
        self._blob = bytearray()
        self._geometry: dict[bytes, tuple[int, int, int, int]] = {}
        self._meshes: dict[tuple, int] = {}
        self._lights: list[dict] = []
        self._srssis: dict = {}
        self._triangles = 0

    # -- buffer ------------------------------------------------------------------------------

    def _view(self, data: bytes, target: int | None = None) -> int:
        # Every view starts on a 4-byte boundary, as float and uint32 accessors require.
        self._blob.extend(b"\0" * (-len(self._blob) % 4))
        offset = len(self._blob)
        self._blob.extend(data)
        self.gltf.bufferViews.append(g.BufferView(buffer=0, byteOffset=offset, byteLength=len(data), target=target))
        return len(self.gltf.bufferViews) - 1

    def _accessor(self, array: np.ndarray, kind: str, component: int, target: int, bounds: bool = False) -> int:
        view = self._view(array.tobytes(), target)
        acc = g.Accessor(bufferView=view, componentType=component, count=int(array.shape[0]), type=kind)
        if bounds:
            acc.min = _floats(array.min(axis=0))
            acc.max = _floats(array.max(axis=0))
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def _add_node(self, node: g.Node) -> int:
        self.gltf.nodes.append(node)
        index = len(self.gltf.nodes) - 1
        self.gltf.scenes[0].nodes.append(index)
        return index

    # -- textures and materials --------------------------------------------------------------

    def add_texture(self, rgb_uint8: np.ndarray, name: str, wrap: str = "repeat") -> int:
        """Embed an sRGB image as PNG; returns the texture index, which is also its image index
        (each texture gets its own image and sampler)."""
        rgb = np.ascontiguousarray(rgb_uint8, dtype=np.uint8)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"texture {name!r} must be (H, W, 3) uint8, got {rgb.shape}")
        png = io.BytesIO()
        PILImage.fromarray(rgb, "RGB").save(png, format="PNG", optimize=False, compress_level=6)
        self.gltf.images.append(g.Image(name=name, mimeType="image/png", bufferView=self._view(png.getvalue())))
        mode = _WRAP[wrap]
        self.gltf.samplers.append(
            g.Sampler(magFilter=g.LINEAR, minFilter=g.LINEAR_MIPMAP_LINEAR, wrapS=mode, wrapT=mode)
        )
        self.gltf.textures.append(
            g.Texture(name=name, source=len(self.gltf.images) - 1, sampler=len(self.gltf.samplers) - 1)
        )
        return len(self.gltf.textures) - 1

    def add_material(
        self,
        name: str,
        base_color=(0.8, 0.8, 0.8),
        base_color_texture: int | None = None,
        emissive=(0.0, 0.0, 0.0),
        emissive_strength: float = 1.0,
        emissive_texture: int | None = None,
    ) -> int:
        """A Lambertian material (metallic 0, roughness 1). Colours are linear; the emitted radiance
        is emissive * emissive_strength, split so that emissiveFactor stays within [0, 1]."""
        emissive = np.asarray(emissive, dtype=np.float64)
        peak = float(emissive.max())
        strength = float(emissive_strength)
        if peak > 1.0:
            emissive, strength = emissive / peak, strength * peak
        pbr = g.PbrMetallicRoughness(
            baseColorFactor=_floats(base_color) + [1.0],
            metallicFactor=0.0,
            roughnessFactor=1.0,
            baseColorTexture=None if base_color_texture is None else g.TextureInfo(index=base_color_texture),
        )
        mat = g.Material(
            name=name,
            pbrMetallicRoughness=pbr,
            emissiveFactor=_floats(emissive),
            emissiveTexture=None if emissive_texture is None else g.TextureInfo(index=emissive_texture),
            doubleSided=False,
        )
        if not math.isclose(strength, 1.0):
            mat.extensions = {_EMISSIVE_STRENGTH: {"emissiveStrength": strength}}
            self._use(_EMISSIVE_STRENGTH)
        self.gltf.materials.append(mat)
        return len(self.gltf.materials) - 1

    def _use(self, extension: str) -> None:
        if extension not in self.gltf.extensionsUsed:
            self.gltf.extensionsUsed.append(extension)

    # -- geometry ----------------------------------------------------------------------------

    def add_mesh(self, name: str, positions, normals, uvs, indices, material: int, matrix=None) -> int:
        """One triangle-list primitive on a new node; returns the node index."""
        pos = np.ascontiguousarray(positions, dtype=np.float32).reshape(-1, 3)
        nrm = np.ascontiguousarray(normals, dtype=np.float32).reshape(-1, 3)
        uv = np.ascontiguousarray(uvs, dtype=np.float32).reshape(-1, 2)
        idx = np.ascontiguousarray(indices, dtype=np.uint32).reshape(-1, 3)
        if not (len(pos) == len(nrm) == len(uv)) or len(idx) == 0:
            raise ValueError(f"mesh {name!r}: attribute counts differ or no triangles")
        if int(idx.max()) >= len(pos):
            raise ValueError(f"mesh {name!r}: index out of range")

        key = b"".join(hashlib.sha1(a.tobytes()).digest() for a in (pos, nrm, uv, idx))
        if not self.share_geometry:
            key += len(self._geometry).to_bytes(8, "little")
        if key not in self._geometry:
            self._geometry[key] = (
                self._accessor(pos, g.VEC3, g.FLOAT, g.ARRAY_BUFFER, bounds=True),
                self._accessor(nrm, g.VEC3, g.FLOAT, g.ARRAY_BUFFER),
                self._accessor(uv, g.VEC2, g.FLOAT, g.ARRAY_BUFFER),
                self._accessor(idx.ravel(), g.SCALAR, g.UNSIGNED_INT, g.ELEMENT_ARRAY_BUFFER),
            )
        mesh_key = (key, material)
        if mesh_key not in self._meshes:
            p, n, t, i = self._geometry[key]
            prim = g.Primitive(
                attributes=g.Attributes(POSITION=p, NORMAL=n, TEXCOORD_0=t),
                indices=i,
                material=material,
                mode=g.TRIANGLES,
            )
            self.gltf.meshes.append(g.Mesh(name=name, primitives=[prim]))
            self._meshes[mesh_key] = len(self.gltf.meshes) - 1
        self._triangles += len(idx)
        node = g.Node(name=name, mesh=self._meshes[mesh_key])
        if matrix is not None and not np.allclose(matrix, np.eye(4)):
            node.matrix = column_major(matrix)
        return self._add_node(node)

    @property
    def triangle_count(self) -> int:
        """Triangles rendered (instances of shared geometry counted each time)."""
        return self._triangles

    # -- lights ------------------------------------------------------------------------------

    def _add_light(self, name: str, light: dict, matrix: np.ndarray) -> int:
        self._lights.append({"name": name, **light})
        self._use(_LIGHTS)
        node = g.Node(name=name, matrix=column_major(matrix))
        node.extensions = {_LIGHTS: {"light": len(self._lights) - 1}}
        return self._add_node(node)

    def add_point_light(self, name: str, position, color, intensity_candela: float, range: float | None = None) -> int:
        light = {"type": "point", "color": _floats(color), "intensity": float(intensity_candela)}
        if range is not None:
            light["range"] = float(range)
        m = np.eye(4)
        m[:3, 3] = position
        return self._add_light(name, light, m)

    def add_spot_light(
        self,
        name: str,
        position,
        direction,
        color,
        intensity_candela: float,
        inner_cone_rad: float,
        outer_cone_rad: float,
    ) -> int:
        if not 0 <= inner_cone_rad < outer_cone_rad <= math.pi / 2:
            raise ValueError("spot cones must satisfy 0 <= inner < outer <= pi/2")
        light = {
            "type": "spot",
            "color": _floats(color),
            "intensity": float(intensity_candela),
            "spot": {"innerConeAngle": float(inner_cone_rad), "outerConeAngle": float(outer_cone_rad)},
        }
        return self._add_light(name, light, _light_matrix(position, direction))

    def add_directional_light(self, name: str, direction, color, intensity_lux: float) -> int:
        light = {"type": "directional", "color": _floats(color), "intensity": float(intensity_lux)}
        # A directional light's position is irrelevant; park it above the origin for editors.
        return self._add_light(name, light, _light_matrix((0.0, 10.0, 0.0), direction))

    # -- cameras, environment, paths ---------------------------------------------------------

    def add_camera_pose(
        self, name: str, matrix_world, yfov_deg: float, aspect: float = 1.0, znear: float = 0.05, zfar: float = 100.0
    ) -> int:
        """A named perspective camera (a scene's named pose); the first one must be "default"."""
        if not self.gltf.cameras and name != "default":
            raise ValueError(f'the first camera pose must be named "default", got {name!r}')
        persp = g.Perspective(
            yfov=math.radians(yfov_deg), aspectRatio=float(aspect), znear=float(znear), zfar=float(zfar)
        )
        self.gltf.cameras.append(g.Camera(name=name, type="perspective", perspective=persp))
        return self._add_node(g.Node(name=name, camera=len(self.gltf.cameras) - 1, matrix=column_major(matrix_world)))

    def set_environment(self, constant=None, strength: float = 1.0, image: int | None = None) -> None:
        """Distant lighting: a constant colour, or an image index (equirectangular, +Y up, row 0 at
        +Y). Both None removes it (a closed scene)."""
        if constant is not None and image is not None:
            raise ValueError("environment is either a constant colour or an image, not both")
        if constant is not None:
            self._srssis["environment"] = {"type": "constant", "color": _floats(constant), "strength": float(strength)}
        elif image is not None:
            if not 0 <= image < len(self.gltf.images):
                raise ValueError(f"no image {image}")
            self._srssis["environment"] = {"type": "image", "image": int(image), "strength": float(strength)}
        else:
            self._srssis.pop("environment", None)

    def set_camera_path(self, name: str, keyframes: Iterable[Mapping], seconds_per_segment: float = 1.0) -> None:
        """keyframes: camera states ({matrixWorld (column-major), fov, aspect, near, far}); a
        matrixWorld may also be given as a 4x4 row-major NumPy matrix."""
        frames = []
        for k in keyframes:
            m = np.asarray(k["matrixWorld"], dtype=np.float64)
            mw = column_major(m) if m.shape == (4, 4) else _floats(m)
            if len(mw) != 16:
                raise ValueError("matrixWorld needs 16 numbers")
            frames.append(
                {
                    "matrixWorld": mw,
                    "fov": float(k["fov"]),
                    "aspect": float(k.get("aspect", 1.0)),
                    "near": float(k.get("near", 0.05)),
                    "far": float(k.get("far", 100.0)),
                }
            )
        if len(frames) < 2:
            raise ValueError("a camera path needs at least two keyframes")
        paths = self._srssis.setdefault("camera_paths", {})
        paths[name] = {"keyframes": frames, "seconds_per_segment": float(seconds_per_segment)}

    # -- output ------------------------------------------------------------------------------

    def to_glb(self) -> bytes:
        gltf = self.gltf
        gltf.buffers = [g.Buffer(byteLength=len(self._blob))]
        gltf.set_binary_blob(bytes(self._blob))
        gltf.extensions = {_LIGHTS: {"lights": self._lights}} if self._lights else {}
        gltf.scenes[0].extras = {"srssis": self._srssis} if self._srssis else {}
        return b"".join(gltf.save_to_bytes())


def add_poses_and_path(builder: GltfBuilder, poses: Mapping[str, Mapping], path, znear=0.05, zfar=100.0) -> None:
    """Embed a scene module's POSES as glTF cameras ("default" first) and its PATH as the "bench"
    camera path; a path entry is a pose dict or the name of a pose."""
    names = ["default"] + [n for n in poses if n != "default"]
    for name in names:
        builder.add_camera_pose(name, pose_matrix(poses[name]), poses[name]["fov"], 1.0, znear, zfar)
    frames = []
    for entry in path:
        pose = poses[entry] if isinstance(entry, str) else entry
        frames.append({"matrixWorld": pose_matrix(pose), "fov": pose["fov"], "aspect": 1.0, "near": znear, "far": zfar})
    builder.set_camera_path("bench", frames)
