"""The Cornell box: a 2 m cube open at +Z, lit only by an emissive square under the ceiling."""

from __future__ import annotations

from srssis.scene.builders import primitives as P
from srssis.scene.builders.gltf_builder import GltfBuilder, add_poses_and_path

DESCRIPTION = "Cornell box: red and green side walls, two rotated blocks, one warm area light; no textures"

# Reflectances and emission of the classic Mitsuba / PBRT Cornell box, linear RGB.
WHITE = (0.725, 0.71, 0.68)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)
LIGHT_RADIANCE = (17.0, 12.0, 4.0)

POSES = {
    "default": {"eye": (0.0, 1.0, 3.7), "target": (0.0, 1.0, 0.0), "up": (0, 1, 0), "fov": 40.0, "roll": 0.0},
    "corner": {"eye": (0.75, 1.7, 0.8), "target": (-0.4, 0.5, -0.6), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    "close": {"eye": (0.05, 0.85, 0.95), "target": (0.35, 0.5, 0.3), "up": (0, 1, 0), "fov": 45.0, "roll": 0.0},
    "tilted": {"eye": (-0.2, 1.1, 0.9), "target": (0.1, 0.9, -1.0), "up": (0, 1, 0), "fov": 55.0, "roll": 20.0},
}

# From the opening into the box and round the blocks.
PATH = [
    "default",
    {"eye": (0.0, 1.0, 2.8), "target": (0.0, 0.95, 0.0), "up": (0, 1, 0), "fov": 40.0, "roll": 0.0},
    {"eye": (0.1, 1.0, 1.9), "target": (0.0, 0.9, -0.2), "up": (0, 1, 0), "fov": 45.0, "roll": 0.0},
    {"eye": (0.3, 1.1, 0.9), "target": (-0.2, 0.7, -0.5), "up": (0, 1, 0), "fov": 50.0, "roll": 0.0},
    {"eye": (-0.3, 1.2, 0.55), "target": (0.3, 0.5, -0.6), "up": (0, 1, 0), "fov": 55.0, "roll": 0.0},
]

_WALLS = ("+x", "-x", "+y", "-y", "+z", "-z")


def _walls(only: tuple[str, ...]) -> P.Mesh:
    """Inward-facing faces of the box, -1..1 x 0..2 x -1..1, 10 x 10 quads each."""
    return P.box((-1, 0, -1), (1, 2, 1), inward=True, divisions=10, omit=[f for f in _WALLS if f not in only])


def _block(size_y: float, angle_deg: float, x: float, z: float) -> P.Mesh:
    block = P.box((-0.3, 0, -0.3), (0.3, size_y, 0.3), divisions=4, omit=("-y",))  # rests on the floor
    return P.transform(block, P.translation(x, 0, z) @ P.rotation_y(angle_deg))


def build() -> bytes:
    b = GltfBuilder()
    white = b.add_material("white", WHITE)
    red = b.add_material("red", RED)
    green = b.add_material("green", GREEN)
    light = b.add_material("light", base_color=(0.78, 0.78, 0.78), emissive=LIGHT_RADIANCE)

    b.add_mesh("floor_ceiling_back", *_walls(("-y", "+y", "-z")), material=white)
    b.add_mesh("left_wall", *_walls(("-x",)), material=red)
    b.add_mesh("right_wall", *_walls(("+x",)), material=green)
    b.add_mesh("tall_block", *_block(1.2, 17.0, -0.33, -0.3), material=white)
    b.add_mesh("short_block", *_block(0.6, -17.0, 0.35, 0.33), material=white)
    # Just below the ceiling so that it is not coplanar with it; faces down only.
    b.add_mesh("area_light", *P.plane(0.5, 0.5, y=1.98, n=2, down=True), material=light)

    add_poses_and_path(b, POSES, PATH)
    return b.to_glb()
