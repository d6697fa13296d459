"""glTF materials as the renderer and the client take them: Lambertian base colour and emission
(textures decoded to linear RGB, factors multiplied in), and the scene's environment light."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pygltflib

from srssis.scene.gltf_reader import GltfReader

_WRAP_MODES = {10497: "repeat", 33071: "clamp", 33648: "mirror"}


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


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def read_texture(reader: GltfReader, info, factor: np.ndarray) -> Texture | None:
    """A glTF textureInfo's image as linear RGB times `factor`, with its wrap mode (None: no texture)."""
    if info is None:
        return None
    if not 0 <= info.index < len(reader.gltf.textures or []):
        reader.fail(f"texture {info.index} does not exist")
    if getattr(info, "texCoord", 0):
        reader.warn("only TEXCOORD_0 is used for textures")
    if (info.extensions or {}).get("KHR_texture_transform"):
        reader.warn("ignoring KHR_texture_transform")
    tex = reader.gltf.textures[info.index]
    if tex.source is None:
        reader.warn(f"texture {info.index} has no image source it can use; ignored")
        return None
    wrap = "repeat"
    if tex.sampler is not None and 0 <= tex.sampler < len(reader.gltf.samplers):
        s = reader.gltf.samplers[tex.sampler]
        ws, wt = _WRAP_MODES.get(s.wrapS or 10497, "repeat"), _WRAP_MODES.get(s.wrapT or 10497, "repeat")
        if ws != wt:
            reader.warn("different wrapS and wrapT: using wrapS for both")
        wrap = ws
    linear = srgb_to_linear(reader.image(tex.source).astype(np.float32) / 255.0)
    return Texture(data=(linear * factor[None, None, :]).astype(np.float32), wrap=wrap)


def read_material(reader: GltfReader, index: int) -> Material:
    """glTF material `index` as the Lambertian the renderer draws (what it cannot draw, warned of)."""
    m = reader.gltf.materials[index]
    pbr = m.pbrMetallicRoughness or pygltflib.PbrMetallicRoughness()
    factor = np.asarray((pbr.baseColorFactor or [1, 1, 1, 1])[:3], np.float32)
    if pbr.metallicRoughnessTexture is not None or (pbr.metallicFactor or 0) > 0:
        reader.warn("metallic/roughness are ignored: every surface is rendered as Lambertian diffuse")
    if m.alphaMode not in (None, "OPAQUE"):
        reader.warn(f"alphaMode {m.alphaMode} is ignored (all surfaces are opaque)")
    if m.normalTexture is not None:
        reader.warn("normal maps are ignored")
    strength = float(((m.extensions or {}).get("KHR_materials_emissive_strength") or {}).get("emissiveStrength", 1.0))
    emissive = np.asarray(m.emissiveFactor or [0, 0, 0], np.float32) * strength
    emissive_tex = read_texture(reader, m.emissiveTexture, emissive) if np.any(emissive > 0) else None
    return Material(
        name=m.name or f"material{index}",
        base_color=factor,
        base_color_texture=read_texture(reader, pbr.baseColorTexture, factor),
        emissive=emissive,
        emissive_texture=emissive_tex,
    )


def read_environment(reader: GltfReader, spec: dict | None) -> dict | None:
    """The scene's environment from its srssis extras: constant radiance or an image (linear)."""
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
