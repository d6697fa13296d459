"""A furnished living room, 8 x 3 x 6 m, closed, lit by point and spot lights and a ceiling panel."""

from __future__ import annotations

import numpy as np

from srssis.scene.builders import primitives as P
from srssis.scene.builders import textures as T
from srssis.scene.builders.gltf_builder import GltfBuilder, add_poses_and_path

DESCRIPTION = (
    "Furnished room (8 x 3 x 6 m): wood floor, brick and wallpaper walls, table, chairs, sofa, shelves; punctual lights"
)

HALF_X, HEIGHT, HALF_Z = 4.0, 3.0, 3.0
TABLE = (0.5, -0.2)  # centre of the dining table on the floor
TABLE_TOP = 0.75

POSES = {
    "default": {"eye": (0.0, 1.6, 2.7), "target": (0.0, 1.0, -1.5), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    "corner": {"eye": (3.6, 2.2, 2.6), "target": (-1.0, 0.6, -1.5), "up": (0, 1, 0), "fov": 65.0, "roll": 0.0},
    "close": {"eye": (0.9, 1.15, 0.55), "target": (0.4, 0.8, -0.2), "up": (0, 1, 0), "fov": 50.0, "roll": 0.0},
    "tilted": {"eye": (-2.0, 1.4, 1.5), "target": (2.4, 1.0, -2.5), "up": (0, 1, 0), "fov": 55.0, "roll": 12.0},
}

# A stroll along the front of the room, turning from the sofa toward the shelves.
PATH = [
    {"eye": (-2.5, 1.6, 2.4), "target": (-3.0, 0.8, -0.5), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    {"eye": (-1.5, 1.6, 2.2), "target": (-1.8, 0.8, -1.0), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    {"eye": (-0.5, 1.6, 2.0), "target": (0.0, 0.9, -1.2), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    {"eye": (0.5, 1.6, 1.9), "target": (1.2, 1.0, -1.5), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    {"eye": (1.5, 1.6, 1.6), "target": (2.3, 1.1, -2.0), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
    {"eye": (2.4, 1.6, 1.0), "target": (2.6, 1.1, -2.5), "up": (0, 1, 0), "fov": 60.0, "roll": 0.0},
]

BOOK_COLORS = [
    (0.45, 0.06, 0.05),
    (0.05, 0.12, 0.35),
    (0.08, 0.25, 0.1),
    (0.6, 0.45, 0.12),
    (0.5, 0.48, 0.42),
    (0.12, 0.1, 0.1),
]


def _materials(b: GltfBuilder) -> dict[str, int]:
    tex = {
        "floor": b.add_texture(T.wood_planks(512, planks=6, base=(156, 104, 62), seed=21), "floor_planks"),
        "brick": b.add_texture(T.bricks(512, seed=22), "brick"),
        "paper": b.add_texture(T.wallpaper(512, seed=23), "wallpaper"),
        "plaster": b.add_texture(T.plaster(256, seed=24), "plaster"),
        "wood": b.add_texture(T.wood_planks(256, planks=2, base=(120, 70, 40), seed=25), "furniture_wood"),
        "sofa": b.add_texture(T.fabric(512, color=(62, 88, 136), seed=26), "sofa_fabric"),
        "rug": b.add_texture(T.fabric(512, color=(150, 44, 40), seed=27), "rug"),
        "marble": b.add_texture(T.marble(512, seed=28), "marble"),
        "crate": b.add_texture(T.wood_planks(256, planks=4, base=(182, 146, 96), seed=29), "crate_wood"),
    }
    mats = {name: b.add_material(name, (1.0, 1.0, 1.0), base_color_texture=t) for name, t in tex.items()}
    mats["red_paint"] = b.add_material("red_paint", (0.55, 0.05, 0.04))
    mats["white_paint"] = b.add_material("white_paint", (0.8, 0.78, 0.74))
    mats["panel"] = b.add_material("ceiling_panel", (0.8, 0.8, 0.8), emissive=(1.0, 0.95, 0.85), emissive_strength=4.0)
    for i, c in enumerate(BOOK_COLORS):
        mats[f"book{i}"] = b.add_material(f"book{i}", c)
    return mats


def _shell(b: GltfBuilder, m: dict[str, int]) -> None:
    lo, hi = (-HALF_X, 0.0, -HALF_Z), (HALF_X, HEIGHT, HALF_Z)

    def faces(keep, material, tile):
        b.add_mesh(f"room_{material}", *P.room_faces(lo, hi, keep, tile), material=m[material])

    faces(("-y",), "floor", 1.2)  # 20 cm boards
    faces(("+y",), "plaster", 2.0)
    faces(("-z",), "brick", 1.2)  # 7.5 cm courses
    faces(("+x", "-x", "+z"), "paper", 1.0)
    skirting = [
        P.box((-HALF_X, 0, -HALF_Z), (HALF_X, 0.1, -HALF_Z + 0.015), omit=("-y", "-z")),
        P.box((-HALF_X, 0, HALF_Z - 0.015), (HALF_X, 0.1, HALF_Z), omit=("-y", "+z")),
        P.box((-HALF_X, 0, -HALF_Z), (-HALF_X + 0.015, 0.1, HALF_Z), omit=("-y", "-x")),
        P.box((HALF_X - 0.015, 0, -HALF_Z), (HALF_X, 0.1, HALF_Z), omit=("-y", "+x")),
    ]
    b.add_mesh("skirting", *P.merge(skirting), material=m["white_paint"])
    b.add_mesh(
        "rug",
        *P.centered_box((TABLE[0], 0.005, TABLE[1]), (3.0, 0.01, 2.2), uv_tile=0.5, omit=("-y",)),
        material=m["rug"],
    )


def legs(width: float, depth: float, height: float, thickness: float, inset: float) -> P.Mesh:
    """Four square legs under a rectangle centred on the origin, standing on y = 0."""
    dx, dz = width / 2 - inset - thickness / 2, depth / 2 - inset - thickness / 2
    return P.merge(
        [
            P.centered_box((sx * dx, height / 2, sz * dz), (thickness, height, thickness), omit=("-y",))
            for sx in (-1, 1)
            for sz in (-1, 1)
        ]
    )


def _table(b: GltfBuilder, m: dict[str, int]) -> None:
    x, z = TABLE
    top = P.centered_box((0, TABLE_TOP - 0.025, 0), (1.6, 0.05, 0.9), uv_tile=0.6)
    frame = P.merge([top, legs(1.6, 0.9, TABLE_TOP - 0.05, 0.07, 0.06)])
    b.add_mesh("table", *P.transform(frame, P.translation(x, 0, z)), material=m["wood"])


def _chair() -> tuple[P.Mesh, P.Mesh]:
    """(wooden frame, upholstered seat) of a chair whose sitter faces +Z, centred on the origin."""
    frame = P.merge(
        [
            legs(0.44, 0.44, 0.43, 0.04, 0.0),
            P.centered_box((-0.2, 0.67, -0.2), (0.04, 0.48, 0.04)),  # back posts
            P.centered_box((0.2, 0.67, -0.2), (0.04, 0.48, 0.04)),
            P.centered_box((0, 0.8, -0.2), (0.36, 0.16, 0.025), uv_tile=0.5),  # back rail
        ]
    )
    seat = P.centered_box((0, 0.45, 0), (0.46, 0.05, 0.46), uv_tile=0.4)
    return frame, seat


def _chairs(b: GltfBuilder, m: dict[str, int]) -> None:
    frame, seat = _chair()
    x, z = TABLE
    # (offset from the table, facing angle): two along each long side, one at the far end.
    places = [((-0.4, 0.7), 180.0), ((0.4, 0.7), 180.0), ((-0.4, -0.7), 0.0), ((0.4, -0.7), 0.0), ((1.1, 0.0), -90.0)]
    for i, ((dx, dz), angle) in enumerate(places):
        # Slightly askew, as chairs are left.
        mat = P.translation(x + dx, 0, z + dz) @ P.rotation_y(angle + 4.0 * ((i * 7) % 3 - 1))
        b.add_mesh(f"chair{i}_frame", *frame, material=m["wood"], matrix=mat)
        b.add_mesh(f"chair{i}_seat", *seat, material=m["sofa"], matrix=mat)


def _sofa(b: GltfBuilder, m: dict[str, int]) -> None:
    # Built facing +Z on the origin, then turned to face +X against the left wall.
    length, depth = 2.0, 0.9
    parts = [
        P.centered_box((0, 0.25, 0), (length, 0.3, depth), uv_tile=0.5, omit=("-y",)),  # base
        P.centered_box((0, 0.6, -depth / 2 + 0.1), (length, 0.7, 0.2), uv_tile=0.5),  # back
        P.centered_box((-length / 2 + 0.1, 0.5, 0.05), (0.2, 0.5, depth - 0.1), uv_tile=0.5),  # arms
        P.centered_box((length / 2 - 0.1, 0.5, 0.05), (0.2, 0.5, depth - 0.1), uv_tile=0.5),
    ]
    for sx in (-0.4, 0.4):  # seat cushions, 12 cm thick
        parts.append(P.centered_box((sx, 0.46, 0.08), (0.78, 0.12, 0.66), divisions=4, uv_tile=0.5, omit=("-y",)))
    feet = legs(length, depth, 0.1, 0.06, 0.05)
    place = P.translation(-HALF_X + depth / 2 + 0.05, 0, 0.0) @ P.rotation_y(90.0)
    b.add_mesh("sofa", *P.transform(P.merge(parts), place), material=m["sofa"])
    b.add_mesh("sofa_feet", *P.transform(feet, place), material=m["wood"])


def _shelves(b: GltfBuilder, m: dict[str, int]) -> None:
    x0, x1, depth, height = 1.6, 3.4, 0.35, 2.0
    z_back = -HALF_Z
    boards = [
        P.box((x0, y, z_back), (x1, y + 0.025, z_back + depth), uv_tile=0.6) for y in (0.08, 0.55, 1.02, 1.49, 1.96)
    ]
    sides = [
        P.box((x, 0, z_back), (x + 0.025, height, z_back + depth), uv_tile=0.6, omit=("-y",)) for x in (x0 - 0.025, x1)
    ]
    b.add_mesh("shelves", *P.merge(boards + sides), material=m["wood"])

    rng = np.random.default_rng(31)
    books: dict[int, list[P.Mesh]] = {i: [] for i in range(len(BOOK_COLORS))}
    for y in (0.105, 0.575, 1.045, 1.515):
        x = x0 + 0.02
        while True:
            w, h, d = rng.uniform(0.025, 0.06), rng.uniform(0.2, 0.34), rng.uniform(0.17, 0.26)
            if x + w > x1 - 0.3:  # leave room at the end of each shelf
                break
            books[int(rng.integers(len(BOOK_COLORS)))].append(
                P.box((x, y, z_back + 0.02), (x + w, y + h, z_back + 0.02 + d), omit=("-y",))
            )
            x += w + rng.uniform(0.0, 0.006)
    for i, meshes in books.items():
        if meshes:
            b.add_mesh(f"books{i}", *P.merge(meshes), material=m[f"book{i}"])
    b.add_mesh(
        "shelf_sphere",
        *P.uv_sphere(0.09, 24, 48, center=(x1 - 0.15, 0.575 + 0.09, z_back + 0.18)),
        material=m["marble"],
    )
    b.add_mesh(
        "shelf_ball",
        *P.uv_sphere(0.07, 24, 48, center=(x1 - 0.15, 1.045 + 0.07, z_back + 0.17)),
        material=m["red_paint"],
    )


def _props(b: GltfBuilder, m: dict[str, int]) -> None:
    x, z = TABLE
    b.add_mesh(
        "table_sphere", *P.uv_sphere(0.11, 32, 64, center=(x - 0.2, TABLE_TOP + 0.11, z + 0.05)), material=m["marble"]
    )
    b.add_mesh(
        "table_ball", *P.uv_sphere(0.07, 24, 48, center=(x + 0.35, TABLE_TOP + 0.07, z - 0.15)), material=m["red_paint"]
    )
    b.add_mesh("floor_sphere", *P.uv_sphere(0.3, 48, 96, center=(-1.6, 0.3, -2.2)), material=m["marble"])
    crates = [
        P.transform(
            P.centered_box((0, 0.25, 0), (0.5, 0.5, 0.5), uv_tile=0.5), P.translation(3.3, 0, 2.3) @ P.rotation_y(8)
        ),
        P.transform(
            P.centered_box((0, 0.25, 0), (0.5, 0.5, 0.5), uv_tile=0.5), P.translation(3.25, 0, 1.65) @ P.rotation_y(-5)
        ),
        P.transform(
            P.centered_box((0, 0.7, 0), (0.4, 0.4, 0.4), uv_tile=0.5), P.translation(3.3, 0, 2.25) @ P.rotation_y(-12)
        ),
    ]
    b.add_mesh("crates", *P.merge(crates), material=m["crate"])


def _lights(b: GltfBuilder, m: dict[str, int]) -> None:
    warm = (1.0, 0.9, 0.75)
    b.add_point_light("lamp_left", (-2.0, 2.6, 0.5), warm, 24.0)
    b.add_point_light("lamp_right", (2.5, 2.6, 1.2), warm, 24.0)
    b.add_spot_light(
        "spot_sofa", (-2.4, 2.9, 0.0), (-1.2, -2.3, 0.0), (1.0, 0.95, 0.9), 60.0, np.radians(20), np.radians(35)
    )
    b.add_spot_light(
        "spot_shelves", (2.5, 2.9, -1.0), (0.0, -1.9, -1.9), (1.0, 0.95, 0.9), 50.0, np.radians(20), np.radians(35)
    )
    b.add_spot_light(
        "spot_table", (TABLE[0], 2.95, TABLE[1]), (0.0, -1.0, 0.0), warm, 25.0, np.radians(25), np.radians(40)
    )
    b.add_mesh(
        "ceiling_panel",
        *P.plane(1.2, 0.6, y=HEIGHT - 0.01, n=2, down=True),
        material=m["panel"],
        matrix=P.translation(-1.0, 0, -1.5),
    )


def build() -> bytes:
    b = GltfBuilder()
    m = _materials(b)
    _shell(b, m)
    _table(b, m)
    _chairs(b, m)
    _sofa(b, m)
    _shelves(b, m)
    _props(b, m)
    _lights(b, m)
    add_poses_and_path(b, POSES, PATH)
    return b.to_glb()
