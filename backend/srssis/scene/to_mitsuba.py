"""A loaded glTF scene (srssis.scene.gltf) → a Mitsuba scene built from its NumPy arrays."""

from __future__ import annotations

import math

import numpy as np

from srssis.scene.gltf import Light, Scene
from srssis.scene.materials import Material, Texture
from srssis.render.variant import mitsuba


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(v) for v in value]}


def _texture(mi, tex: Texture) -> dict:
    # Float bitmaps are taken as linear: the glTF loader has already decoded sRGB and applied the factor.
    return {
        "type": "bitmap",
        "bitmap": mi.Bitmap(np.ascontiguousarray(tex.data, dtype=np.float32)),
        "raw": True,
        "filter_type": "bilinear",
        "wrap_mode": tex.wrap,
    }


def _bsdf(mi, material: Material):
    reflectance = _texture(mi, material.base_color_texture) if material.base_color_texture else _rgb(np.clip(material.base_color, 0, 1))
    return mi.load_dict({"type": "diffuse", "reflectance": reflectance})


def _area_emitter(mi, material: Material):
    radiance = _texture(mi, material.emissive_texture) if material.emissive_texture else _rgb(material.emissive)
    return mi.load_dict({"type": "area", "radiance": radiance})


def _mesh(mi, mesh, bsdf, emitter):
    props = mi.Properties()
    props["bsdf"] = bsdf
    if emitter is not None:
        props["emitter"] = emitter
    has_uv = mesh.uvs is not None
    out = mi.Mesh(mesh.name, len(mesh.positions), len(mesh.indices), props=props, has_vertex_normals=True, has_vertex_texcoords=has_uv)
    params = mi.traverse(out)
    params["vertex_positions"] = np.ascontiguousarray(mesh.positions, np.float32).ravel()
    params["vertex_normals"] = np.ascontiguousarray(mesh.normals, np.float32).ravel()
    if has_uv:
        params["vertex_texcoords"] = np.ascontiguousarray(mesh.uvs, np.float32).ravel()
    params["faces"] = np.ascontiguousarray(mesh.indices, np.uint32).ravel()
    params.update()
    return out


def _spot_to_world(mi, light: Light):
    # Mitsuba's spot shines down its local +Z; glTF's down the node's -Z.
    d = light.direction / np.linalg.norm(light.direction)
    up = [0.0, 1.0, 0.0] if abs(d[1]) < 0.99 else [1.0, 0.0, 0.0]
    return mi.ScalarTransform4f().look_at(origin=light.position.tolist(), target=(light.position + d).tolist(), up=up)


def _light(mi, light: Light) -> dict:
    if light.kind == "point":
        return {"type": "point", "position": light.position.tolist(), "intensity": _rgb(light.color)}
    if light.kind == "spot":
        outer = math.degrees(min(max(light.outer_cone, 1e-3), math.pi / 2))
        inner = math.degrees(min(max(light.inner_cone, 0.0), light.outer_cone))
        return {"type": "spot", "to_world": _spot_to_world(mi, light), "intensity": _rgb(light.color),
                "cutoff_angle": outer, "beam_width": min(inner, outer - 1e-3)}
    return {"type": "directional", "direction": light.direction.tolist(), "irradiance": _rgb(light.color)}


def _environment(mi, env: dict) -> dict:
    if env["type"] == "constant":
        return {"type": "constant", "radiance": _rgb(env["radiance"])}
    return {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(env["data"], np.float32)), "scale": env["strength"]}


def to_mitsuba(scene: Scene):
    """Build the Mitsuba scene. The sensor is not part of it: the sampler passes its own."""
    mi = mitsuba()
    bsdfs = [_bsdf(mi, m) for m in scene.materials]
    desc: dict = {"type": "scene"}
    for i, mesh in enumerate(scene.meshes):
        material = scene.materials[mesh.material]
        emitter = _area_emitter(mi, material) if material.is_emissive else None
        desc[f"mesh{i:05d}"] = _mesh(mi, mesh, bsdfs[mesh.material], emitter)
    for i, light in enumerate(scene.lights):
        desc[f"light{i:03d}"] = _light(mi, light)
    if scene.environment:
        desc["environment"] = _environment(mi, scene.environment)
    return mi.load_dict(desc)
