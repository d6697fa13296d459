"""A Sponza-like courtyard: two storeys of arcades on both long sides, open to a sunlit sky."""

from __future__ import annotations

import math

import numpy as np

from srssis.scene.builders import primitives as P
from srssis.scene.builders import textures as T
from srssis.scene.builders.gltf_builder import GltfBuilder, add_poses_and_path

DESCRIPTION = "Atrium (20 x 14 m courtyard): two storeys of fluted columns and arches, stone and brick, sun and sky"

HALF_LEN = 10.0  # courtyard and galleries run along x in [-10, 10]
COURT = 4.0  # column axes at z = +-4
OUTER = 7.0  # outer walls at z = +-7
BAY = 2.5  # column spacing; the end arches spring from the end walls
ARCH_RADIUS = 0.95
ARCH_DEPTH = 0.6
SLAB = 0.25
# (floor level, column height to the top of the abacus, arch panel height) per storey.
STOREYS = [(0.0, 3.05, 1.45), (4.5 + SLAB, 2.5, 1.25)]
ROOF = STOREYS[1][0] + STOREYS[1][1] + STOREYS[1][2]  # 8.5
PARAPET_TOP = ROOF + SLAB + 0.85
WALL_TOP = PARAPET_TOP

SUN_DIRECTION = (0.3, -1.0, -0.45)  # elevation ~62 degrees, from the +z side: lights the -z arcade
SUN_LUX = 4.5
SKY = (0.4, 0.5, 0.7)
SKY_STRENGTH = 1.0

POSES = {
    "default": {"eye": (-8.0, 1.7, 0.0), "target": (4.0, 2.4, 0.0), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    "gallery": {"eye": (7.0, 1.7, -5.6), "target": (-6.0, 1.6, -4.6), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    "upper": {"eye": (7.0, 6.45, -5.8), "target": (-5.0, 5.6, -4.0), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    "tilted": {"eye": (3.0, 1.7, 2.0), "target": (-3.0, 3.6, -3.8), "up": (0, 1, 0), "fov": 70.0, "roll": -10.0},
}

# Walking down the courtyard, looking along it and turning toward the sunlit arcade.
PATH = [
    {
        "eye": (-7.0 + k, 1.7, -1.5 + 0.2 * math.sin(k)),
        "target": (-1.0 + 1.4 * k, 2.0, -1.5 - 0.5 * k),
        "up": (0, 1, 0),
        "fov": 60.0,
        "roll": 0.0,
    }
    for k in range(7)
]


def _materials(b: GltfBuilder) -> dict[str, int]:
    tex = {
        "paving": b.add_texture(
            T.blocks(
                512, rows=2, cols=2, color=(176, 170, 158), mortar=(120, 114, 104), mortar_px=4, jitter=0.12, seed=41
            ),
            "paving",
        ),
        "stone": b.add_texture(T.stone_blocks(512, seed=42), "stone_blocks"),
        "brick": b.add_texture(T.bricks(512, seed=43), "brick"),
        "marble": b.add_texture(T.marble(512, base=(226, 218, 200), seed=44), "column_marble"),
        "plaster": b.add_texture(T.plaster(256, color=(214, 204, 184), seed=45), "vault_plaster"),
    }
    return {name: b.add_material(name, (1.0, 1.0, 1.0), base_color_texture=t) for name, t in tex.items()}


def column(height: float) -> P.Mesh:
    """A Tuscan-ish column standing on y = 0: square plinth, two torus mouldings, a fluted shaft,
    a neck ring, a quarter-round echinus and a square abacus on top at `height`."""
    shaft_r, plinth, abacus_h, echinus_h = 0.22, 0.22, 0.1, 0.12
    shaft_top = height - abacus_h - echinus_h
    s = np.linspace(1.0, 0.0, 12)  # top to bottom, outside on the left
    echinus = P.lathe(shaft_r + 0.08 * np.sin(s * math.pi / 2), shaft_top + echinus_h * s, 96, uv_tile=1.0)
    return P.merge(
        [
            P.centered_box((0, plinth / 2, 0), (0.62, plinth, 0.62), uv_tile=1.0, omit=("-y",)),
            P.torus(0.25, 0.055, y=plinth + 0.055, n_major=96, n_minor=24, uv_tile=1.0),
            P.torus(0.232, 0.035, y=plinth + 0.13, n_major=96, n_minor=16, uv_tile=1.0),
            P.fluted_shaft(
                shaft_r, plinth + 0.1, shaft_top, flutes=20, depth=0.05, segments=160, rings=12, uv_tile=1.0
            ),
            P.torus(shaft_r + 0.005, 0.03, y=shaft_top, n_major=96, n_minor=16, uv_tile=1.0),
            echinus,
            P.centered_box((0, height - abacus_h / 2, 0), (0.66, abacus_h, 0.66), uv_tile=1.0),
        ]
    )


def _arcade_side(b: GltfBuilder, m: dict[str, int], side: np.ndarray, label: str) -> None:
    """One long side of both storeys, built along z = +COURT and placed by `side` (identity, or a
    half turn for the opposite side, which keeps every node transform a rotation)."""
    xs_cols = np.arange(-HALF_LEN + BAY, HALF_LEN - BAY / 2, BAY)
    xs_arches = np.arange(-HALF_LEN + BAY / 2, HALF_LEN, BAY)
    slab_z0 = COURT - ARCH_DEPTH / 2
    for level, (floor, col_h, arch_h) in enumerate(STOREYS):
        col = column(col_h)
        arch = P.arch(BAY / 2, ARCH_RADIUS, arch_h, ARCH_DEPTH, segments=96, depth_segments=6, uv_tile=2.0)
        for i, x in enumerate(xs_cols):
            b.add_mesh(
                f"{label}_column{level}_{i}", *col, material=m["marble"], matrix=side @ P.translation(x, floor, COURT)
            )
        for i, x in enumerate(xs_arches):
            b.add_mesh(
                f"{label}_arch{level}_{i}",
                *arch,
                material=m["stone"],
                matrix=side @ P.translation(x, floor + col_h, COURT),
            )
        # The slab above the arches: the upper gallery's floor (or the roof) and the vault below.
        lo, hi = (-HALF_LEN, floor + col_h + arch_h, slab_z0), (HALF_LEN, floor + col_h + arch_h + SLAB, OUTER)
        slab = P.box(lo, hi, divisions=40, uv_tile=2.0, omit=("-y", "+x", "-x", "+z"))
        vault = P.box(lo, hi, divisions=40, uv_tile=2.0, omit=("+y", "+x", "-x", "+z", "-z"))
        b.add_mesh(f"{label}_slab{level}", *P.transform(slab, side), material=m["paving"] if level == 0 else m["stone"])
        b.add_mesh(f"{label}_vault{level}", *P.transform(vault, side), material=m["plaster"])
    # A balustrade wall in each upper bay (the end bays run into the end walls), and a parapet
    # along the roof edge.
    floor = STOREYS[1][0]
    piers = np.concatenate([[-HALF_LEN], xs_cols, [HALF_LEN]])
    walls = []
    for x0, x1 in zip(piers[:-1], piers[1:], strict=True):
        x0 += 0.0 if x0 == -HALF_LEN else 0.33
        x1 -= 0.0 if x1 == HALF_LEN else 0.33
        walls.append(P.box((x0, floor, COURT - 0.12), (x1, floor + 0.9, COURT + 0.12), uv_tile=2.0, omit=("-y",)))
    walls.append(
        P.box(
            (-HALF_LEN, ROOF + SLAB, slab_z0),
            (HALF_LEN, PARAPET_TOP, slab_z0 + 0.25),
            divisions=40,
            uv_tile=2.0,
            omit=("-y", "+x", "-x"),
        )
    )
    b.add_mesh(f"{label}_parapets", *P.transform(P.merge(walls), side), material=m["stone"])


def _enclosure(b: GltfBuilder, m: dict[str, int]) -> None:
    floor = P.plane(2 * HALF_LEN, 2 * OUTER, n=40, uv_tile=2.0)
    b.add_mesh("floor", *floor, material=m["paving"])
    long_walls = P.box(
        (-HALF_LEN, 0, -OUTER),
        (HALF_LEN, ROOF + SLAB, OUTER),
        inward=True,
        divisions=40,
        uv_tile=1.5,
        omit=("+x", "-x", "+y", "-y"),
    )
    b.add_mesh("outer_walls", *long_walls, material=m["brick"])
    end_walls = P.box(
        (-HALF_LEN, 0, -OUTER),
        (HALF_LEN, WALL_TOP, OUTER),
        inward=True,
        divisions=40,
        uv_tile=2.0,
        omit=("+y", "-y", "+z", "-z"),
    )
    b.add_mesh("end_walls", *end_walls, material=m["stone"])


def build() -> bytes:
    b = GltfBuilder()
    m = _materials(b)
    _enclosure(b, m)
    _arcade_side(b, m, np.eye(4), "north")
    _arcade_side(b, m, P.rotation_y(180.0), "south")
    b.add_directional_light("sun", SUN_DIRECTION, (1.0, 0.95, 0.88), SUN_LUX)
    b.set_environment(constant=SKY, strength=SKY_STRENGTH)
    add_poses_and_path(b, POSES, PATH)
    return b.to_glb()
