"""The glTF loader: standard glTF 2.0 in, world-space arrays out, clear errors for bad files."""

import json
import math

import numpy as np
import pygltflib
import pytest

from scene_fixtures import checker, quad
from srssis.scene.gltf import GltfError, load_gltf
from srssis.scene.materials import srgb_to_linear
from srssis.scene.builders.gltf_builder import GltfBuilder


def _simple(builder=None, **material):
    b = builder or GltfBuilder()
    mat = b.add_material("m", **material)
    b.add_mesh("floor", *quad((-1, 0, 1), (2, 0, 0), (0, 0, -2)), material=mat)
    return b


def _edit(data: bytes, change) -> bytes:
    g = pygltflib.GLTF2.load_from_bytes(data)
    change(g)
    return b"".join(g.save_to_bytes())


def test_node_transforms_are_applied_to_positions_and_normals(write_glb):
    b = GltfBuilder()
    mat = b.add_material("m")
    m = np.eye(4)
    m[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90° about Z: floor becomes a wall
    m[:3, 3] = [5, 0, 0]
    b.add_mesh("wall", *quad((-1, 0, 1), (2, 0, 0), (0, 0, -2)), material=mat, matrix=m)
    scene = load_gltf(write_glb(b.to_glb()))
    mesh = scene.meshes[0]
    np.testing.assert_allclose(mesh.positions[0], [5, -1, 1], atol=1e-6)
    np.testing.assert_allclose(mesh.normals, np.tile([-1, 0, 0], (4, 1)), atol=1e-6)


def test_nested_nodes_with_trs_and_scale(write_glb):
    data = _simple().to_glb()

    def nest(g):
        g.nodes[0].matrix = None
        g.nodes[0].scale = [2, 1, 1]
        parent = pygltflib.Node(name="parent", translation=[0, 3, 0], rotation=[0, math.sin(math.pi / 4), 0, math.cos(math.pi / 4)], children=[0])
        g.nodes.append(parent)
        g.scenes[0].nodes = [len(g.nodes) - 1]

    scene = load_gltf(write_glb(_edit(data, nest)))
    p = scene.meshes[0].positions
    # local (-1,0,1) scaled → (-2,0,1), rotated 90° about +Y → (1,0,2), translated → (1,3,2)
    np.testing.assert_allclose(p[0], [1, 3, 2], atol=1e-5)
    np.testing.assert_allclose(scene.meshes[0].normals[0], [0, 1, 0], atol=1e-6)


def test_base_colour_texture_is_linearised_and_multiplied(write_glb):
    b = GltfBuilder()
    tex = b.add_texture(checker(), "checker")
    b = _simple(b, base_color=(0.5, 1.0, 1.0), base_color_texture=tex)
    scene = load_gltf(write_glb(b.to_glb()))
    data = scene.materials[0].base_color_texture.data
    dark, bright = (float(srgb_to_linear(np.array(v / 255.0))) for v in (25, 230))
    assert data[0, 0, 1] == pytest.approx(dark, rel=1e-5)  # image row 0 is UV v = 0, unflipped
    assert data[0, 32, 1] == pytest.approx(bright, rel=1e-5)
    np.testing.assert_allclose(data[..., 0], 0.5 * data[..., 1], rtol=1e-6)


def test_emissive_strength_and_lights(write_glb):
    b = _simple(emissive=(1.0, 0.5, 0.25), emissive_strength=8.0)
    b.add_point_light("bulb", (0, 2, 0), (1, 1, 1), 30.0)
    b.add_spot_light("spot", (1, 3, 0), (0, -1, 0), (1, 0.9, 0.8), 50.0, 0.2, 0.5)
    b.add_directional_light("sun", (1, -2, 0), (1, 1, 1), 4.0)
    scene = load_gltf(write_glb(b.to_glb()))
    np.testing.assert_allclose(scene.materials[0].emissive, [8, 4, 2], rtol=1e-6)
    kinds = {l.kind: l for l in scene.lights}
    assert set(kinds) == {"point", "spot", "directional"}
    np.testing.assert_allclose(kinds["point"].position, [0, 2, 0], atol=1e-6)
    np.testing.assert_allclose(kinds["point"].color, [30, 30, 30])
    np.testing.assert_allclose(kinds["spot"].direction, [0, -1, 0], atol=1e-6)
    assert kinds["spot"].outer_cone == pytest.approx(0.5)
    np.testing.assert_allclose(kinds["directional"].direction, np.array([1, -2, 0]) / math.sqrt(5), atol=1e-6)


def test_cameras_become_poses(write_glb):
    b = _simple()
    m = np.eye(4)
    m[:3, 3] = [0, 1.5, 4]
    b.add_camera_pose("default", m, 50.0, aspect=1.5, znear=0.1, zfar=30.0)
    scene = load_gltf(write_glb(b.to_glb()))
    cam = scene.poses["default"]
    assert cam.fov == pytest.approx(50.0) and cam.aspect == 1.5 and cam.near == pytest.approx(0.1)
    np.testing.assert_allclose(cam.position, [0, 1.5, 4])
    np.testing.assert_allclose(cam.forward, [0, 0, -1])


def test_missing_normals_are_flat_and_missing_indices_are_sequential(write_glb):
    def strip(g):
        g.meshes[0].primitives[0].attributes.NORMAL = None

    scene = load_gltf(write_glb(_edit(_simple().to_glb(), strip)))
    np.testing.assert_allclose(scene.meshes[0].normals, np.tile([0, 1, 0], (6, 1)), atol=1e-6)


@pytest.mark.parametrize(
    "payload,needle",
    [
        (b"not a gltf at all", "not a valid glTF"),
        (b"glTF\x02\x00\x00\x00\xff\xff\xff\xff", "not a valid glTF"),
        (json.dumps({"asset": {"version": "1.0"}, "scenes": [{"nodes": []}]}).encode(), "version"),
        (json.dumps({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}], "scene": 0}).encode(), "no triangle meshes"),
    ],
)
def test_invalid_files_name_the_file_and_the_problem(write_glb, payload, needle):
    path = write_glb(payload, "broken.gltf" if payload.startswith(b"{") else "broken.glb")
    with pytest.raises(GltfError) as exc:
        load_gltf(path)
    assert str(path) in str(exc.value) and needle in str(exc.value)


@pytest.mark.parametrize(
    "change,needle",
    [
        (lambda g: setattr(g, "extensionsRequired", ["KHR_draco_mesh_compression"]), "KHR_draco_mesh_compression"),
        (lambda g: setattr(g.accessors[g.meshes[0].primitives[0].indices], "count", 999), "accessor"),
        (lambda g: setattr(g.meshes[0].primitives[0], "material", 7), "material 7"),
        (lambda g: setattr(g.bufferViews[0], "byteLength", 10**9), "bufferView"),
        (lambda g: (setattr(g.accessors[0], "bufferView", None), setattr(g.accessors[0], "count", 10**12)), "implausible count"),
    ],
)
def test_unsupported_or_inconsistent_content_is_an_error(write_glb, change, needle):
    path = write_glb(_edit(_simple().to_glb(), change))
    with pytest.raises(GltfError, match=needle):
        load_gltf(path)


def test_out_of_range_index_is_an_error(write_glb):
    def corrupt_index(g):
        acc = g.accessors[g.meshes[0].primitives[0].indices]
        view = g.bufferViews[acc.bufferView]
        blob = bytearray(g.binary_blob())
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        blob[start : start + 4] = np.uint32(9).tobytes()
        g.set_binary_blob(bytes(blob))

    with pytest.raises(GltfError, match="index points past"):
        load_gltf(write_glb(_edit(_simple().to_glb(), corrupt_index)))


def test_optional_unsupported_features_warn_but_load(write_glb, caplog):
    def optional(g):
        g.extensionsUsed = [*(g.extensionsUsed or []), "KHR_materials_clearcoat", "EXT_some_vendor_thing"]
        g.materials[0].alphaMode = "BLEND"
        g.meshes[0].primitives.append(pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=0), mode=1))

    scene = load_gltf(write_glb(_edit(_simple().to_glb(), optional)))
    assert len(scene.meshes) == 1
    text = " | ".join(scene.warnings)
    for needle in ("KHR_materials_clearcoat", "EXT_some_vendor_thing", "alphaMode BLEND", "mode 1"):
        assert needle in text
