"""A billiards hall: a 9-ft pool table with a racked set of sixteen finely tessellated balls under
three hanging lamps."""

from __future__ import annotations

import math

import numpy as np

from srssis.scene.builders import primitives as P
from srssis.scene.builders import textures as T
from srssis.scene.builders.gltf_builder import GltfBuilder, add_poses_and_path

DESCRIPTION = "Billiards hall: pool table, 16 racked balls (1M+ triangles), three hanging lamps with spot lights"

HALF_X, HEIGHT, HALF_Z = 4.0, 3.0, 3.0
CLOTH_Y = 0.79  # playing surface height
HALF_LEN, HALF_WID = 1.27, 0.635  # playing surface, 2.54 x 1.27 m
CUSHION_W, CUSHION_H = 0.05, 0.037
RAIL_W = 0.14
RAIL_TOP = CLOTH_Y + 0.045
BALL_R = 0.028575
BALL_TRIANGLES = 64_000  # per ball: 16 of them carry the scene past a million triangles
POCKET_R = 0.062
LAMP_XS = (-0.85, 0.0, 0.85)
SHADE_BOTTOM = 1.72
SPOT_CANDELA = 6.0
FILL_CANDELA = 10.0

# Ball colours in sRGB, the usual American set: 1-7 solids, 8 black, 9-15 the same colours striped.
BALL_COLORS = {
    1: (236, 186, 20),
    2: (24, 56, 160),
    3: (200, 30, 34),
    4: (86, 40, 132),
    5: (236, 110, 24),
    6: (20, 120, 60),
    7: (120, 30, 36),
    8: (18, 18, 20),
}

POSES = {
    "default": {"eye": (-2.3, 1.55, 1.6), "target": (0.3, 0.8, 0.0), "up": (0, 1, 0), "fov": 55.0, "roll": 0.0},
    "corner": {"eye": (3.5, 2.4, 2.6), "target": (0.0, 0.8, 0.0), "up": (0, 1, 0), "fov": 55.0, "roll": 0.0},
    "close": {"eye": (1.05, 0.98, 0.35), "target": (0.72, 0.82, 0.0), "up": (0, 1, 0), "fov": 40.0, "roll": 0.0},
    "shot": {"eye": (-1.65, 0.98, 0.12), "target": (0.8, 0.82, 0.0), "up": (0, 1, 0), "fov": 45.0, "roll": 8.0},
}

# Half a lap round the table at 2.1 m, about a metre between keyframes, always facing the rack.
PATH = [
    {
        "eye": (2.1 * math.cos(a), 1.5, 2.1 * math.sin(a)),
        "target": (0.3, 0.8, 0.0),
        "up": (0, 1, 0),
        "fov": 55.0,
        "roll": 0.0,
    }
    for a in np.radians([200, 228, 256, 284, 312, 340])
]


def _materials(b: GltfBuilder) -> dict[str, int]:
    tex = {
        "felt": b.add_texture(T.felt(512, seed=51), "cloth"),
        "wood": b.add_texture(T.wood_planks(256, planks=2, base=(110, 52, 26), seed=52), "table_wood"),
        "floor": b.add_texture(T.wood_planks(512, planks=8, base=(132, 90, 56), seed=53), "floor_boards"),
        "paper": b.add_texture(T.wallpaper(512, ground=(96, 124, 98), ink=(168, 140, 80), seed=54), "wallpaper"),
        "panel": b.add_texture(T.wood_planks(256, planks=4, base=(120, 72, 40), seed=55), "wainscot"),
        "plaster": b.add_texture(T.plaster(256, seed=56), "ceiling"),
    }
    m = {name: b.add_material(name, (1.0, 1.0, 1.0), base_color_texture=t) for name, t in tex.items()}
    m["pocket"] = b.add_material("pocket", (0.02, 0.02, 0.02))
    m["leather"] = b.add_material("leather", (0.08, 0.05, 0.03))
    m["shade_out"] = b.add_material("shade_outside", (0.05, 0.22, 0.1))
    m["shade_in"] = b.add_material("shade_inside", (0.85, 0.83, 0.78))
    m["brass"] = b.add_material("brass", (0.45, 0.32, 0.12))
    m["bulb"] = b.add_material("bulb", (0.9, 0.9, 0.9), emissive=(1.0, 0.86, 0.62), emissive_strength=20.0)
    return m


def _room(b: GltfBuilder, m: dict[str, int]) -> None:
    lo, hi = (-HALF_X, 0.0, -HALF_Z), (HALF_X, HEIGHT, HALF_Z)

    def faces(keep, material, tile):
        b.add_mesh(f"room_{material}", *P.room_faces(lo, hi, keep, tile), material=m[material])

    faces(("-y",), "floor", 1.6)
    faces(("+y",), "plaster", 2.0)
    faces(("+x", "-x", "+z", "-z"), "paper", 1.0)
    # Wood wainscot, 1 m high and 2 cm proud of the walls, as an inward box with no top or bottom.
    t = 0.02
    wainscot = P.box(
        (-HALF_X + t, 0, -HALF_Z + t),
        (HALF_X - t, 1.0, HALF_Z - t),
        inward=True,
        divisions=16,
        uv_tile=1.0,
        omit=("+y", "-y"),
    )
    cap = [
        P.box((-HALF_X, 1.0, -HALF_Z), (HALF_X, 1.02, -HALF_Z + t + 0.01), omit=("-z",)),
        P.box((-HALF_X, 1.0, HALF_Z - t - 0.01), (HALF_X, 1.02, HALF_Z), omit=("+z",)),
        P.box((-HALF_X, 1.0, -HALF_Z), (-HALF_X + t + 0.01, 1.02, HALF_Z), omit=("-x",)),
        P.box((HALF_X - t - 0.01, 1.0, -HALF_Z), (HALF_X, 1.02, HALF_Z), omit=("+x",)),
    ]
    b.add_mesh("wainscot", *P.merge([wainscot] + cap), material=m["panel"])


def _turned_leg(height: float) -> P.Mesh:
    """A lathe-turned table leg: beads along its height and a flat foot (its top is hidden under the apron)."""
    s = np.linspace(1.0, 0.0, 48)  # top to bottom
    r = 0.055 + 0.02 * np.sin(s * math.pi * 3) ** 2 + 0.025 * np.exp(-(((s - 0.25) / 0.1) ** 2))
    side = P.lathe(r, s * height, 48, uv_tile=0.5)
    return P.merge([side, P.disc(r[-1], 0.0, 48, facing_up=False, uv_tile=0.5)])


def _table(b: GltfBuilder, m: dict[str, int]) -> None:
    lx, lz = HALF_LEN, HALF_WID
    bed = P.box(
        (-lx - 0.02, CLOTH_Y - 0.05, -lz - 0.02),
        (lx + 0.02, CLOTH_Y, lz + 0.02),
        divisions=24,
        uv_tile=0.5,
        omit=("-y",),
    )
    # Cushions along each side, broken at the six pockets.
    gap = POCKET_R * 1.6
    cushions = []
    for sz in (-1, 1):
        z0, z1 = sorted((sz * lz, sz * (lz + CUSHION_W)))
        for x0, x1 in ((-lx + gap, -gap * 0.8), (gap * 0.8, lx - gap)):
            cushions.append(P.box((x0, CLOTH_Y, z0), (x1, CLOTH_Y + CUSHION_H, z1), uv_tile=0.5, omit=("-y",)))
    for sx in (-1, 1):
        x0, x1 = sorted((sx * lx, sx * (lx + CUSHION_W)))
        cushions.append(P.box((x0, CLOTH_Y, -lz + gap), (x1, CLOTH_Y + CUSHION_H, lz - gap), uv_tile=0.5, omit=("-y",)))
    b.add_mesh("cloth", *P.merge([bed] + cushions), material=m["felt"])

    ox, oz = lx + CUSHION_W + RAIL_W, lz + CUSHION_W + RAIL_W
    ix, iz = lx + CUSHION_W, lz + CUSHION_W
    y0 = CLOTH_Y - 0.12
    rails = [
        P.box((-ox, y0, iz), (ox, RAIL_TOP, oz), uv_tile=0.5),
        P.box((-ox, y0, -oz), (ox, RAIL_TOP, -iz), uv_tile=0.5),
        P.box((ix, y0, -iz), (ox, RAIL_TOP, iz), uv_tile=0.5),
        P.box((-ox, y0, -iz), (-ix, RAIL_TOP, iz), uv_tile=0.5),
    ]
    apron = P.box((-ox + 0.04, 0.55, -oz + 0.04), (ox - 0.04, y0, oz - 0.04), uv_tile=0.5, omit=("+y",))
    leg = _turned_leg(0.55)
    b.add_mesh("rails", *P.merge(rails + [apron]), material=m["wood"])
    for i, (x, z) in enumerate((sx * (ox - 0.16), sz * (oz - 0.16)) for sx in (-1, 0, 1) for sz in (-1, 1)):
        b.add_mesh(f"leg{i}", *leg, material=m["wood"], matrix=P.translation(x, 0, z))

    # Pockets: a black disc on the cloth with a leather rim, shared by all six.
    hole = P.cylinder(POCKET_R, CLOTH_Y, CLOTH_Y + 0.002, segments=64, uv_tile=0.2)
    rim = P.torus(POCKET_R, 0.012, y=CLOTH_Y + 0.004, n_major=64, n_minor=12)
    for i, (sx, sz) in enumerate((sx, sz) for sx in (-1, 0, 1) for sz in (-1, 1)):
        # Each pocket sits a little outside the playing surface, under the end of its cushions.
        pos = P.translation(sx * (lx + 0.012), 0, sz * (lz + 0.012))
        b.add_mesh(f"pocket{i}", *hole, material=m["pocket"], matrix=pos)
        b.add_mesh(f"pocket{i}_rim", *rim, material=m["leather"], matrix=pos)


def _rack_positions() -> list[tuple[int, float, float]]:
    """(number, x, z) of the fifteen object balls racked with the apex on the foot spot."""
    order = [1, 9, 2, 10, 8, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15]  # 8 in the middle of the third row
    foot_spot = HALF_LEN / 2
    pitch = 2 * BALL_R * 1.002  # a hair apart so that the spheres do not interpenetrate
    numbers = iter(order)
    return [
        (next(numbers), foot_spot + row * pitch * math.sqrt(3) / 2, (j - row / 2) * pitch)
        for row in range(5)
        for j in range(row + 1)
    ]


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation (from a random unit quaternion) so that the balls' numbers face every which way."""
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return m


def _balls(b: GltfBuilder) -> None:
    sphere = P.uv_sphere(BALL_R, triangles=BALL_TRIANGLES)
    rng = np.random.default_rng(57)
    balls = _rack_positions() + [(0, -HALF_LEN / 2, 0.06)]  # cue ball behind the head string
    for number, x, z in balls:
        color = BALL_COLORS.get(number if number <= 8 else number - 8, (240, 236, 222))
        tex = b.add_texture(T.billiard_ball(number, color, width=512), f"ball{number}", wrap="repeat")
        mat = b.add_material(f"ball{number}", (1.0, 1.0, 1.0), base_color_texture=tex)
        place = P.translation(x, CLOTH_Y + BALL_R, z) @ _random_rotation(rng)
        b.add_mesh(f"ball{number}", *sphere, material=mat, matrix=place)


def _lamp() -> dict[str, P.Mesh]:
    """One pendant lamp hanging from the ceiling with its shade's rim at SHADE_BOTTOM, at x = z = 0."""
    h, r_top, r_bottom = 0.2, 0.07, 0.24
    top = SHADE_BOTTOM + h

    def shade(inset: float) -> P.Mesh:
        cone = P.cylinder(
            r_bottom - inset, SHADE_BOTTOM, top - inset, 128, rings=8, caps=False, radius_top=r_top - inset
        )
        return P.merge([cone, P.disc(r_top - inset, top - inset, 128)])

    # A thin metal shade: dark enamel outside, white inside (4 mm in) to throw the light down.
    outside, inside = shade(0.0), P.flip(shade(0.004))
    fittings = P.merge(
        [
            P.torus(r_bottom - 0.002, 0.006, y=SHADE_BOTTOM, n_major=128, n_minor=12),  # rolled rim
            P.cylinder(0.004, top, HEIGHT, segments=12, caps=False),  # cord
            P.cylinder(0.05, HEIGHT - 0.03, HEIGHT, segments=48, caps=True),  # ceiling rose
            P.cylinder(0.018, top - 0.06, top - 0.004, segments=32),  # bulb holder
        ]
    )
    bulb = P.uv_sphere(0.035, 24, 48, center=(0.0, top - 0.095, 0.0))
    return {"shade_out": outside, "shade_in": inside, "brass": fittings, "bulb": bulb}


def _lamps(b: GltfBuilder, m: dict[str, int]) -> None:
    lamp = _lamp()
    bulb_bottom = float(lamp["bulb"].positions[:, 1].min())
    for i, x in enumerate(LAMP_XS):
        for part, mesh in lamp.items():
            b.add_mesh(f"lamp{i}_{part}", *mesh, material=m[part], matrix=P.translation(x, 0, 0))
        # Just under the glowing bulb, not inside it, so that the bulb geometry cannot shadow it.
        b.add_spot_light(
            f"lamp{i}_spot",
            (x, bulb_bottom - 0.005, 0.0),
            (0, -1, 0),
            (1.0, 0.88, 0.7),
            SPOT_CANDELA,
            math.radians(35),
            math.radians(58),
        )
    # Fill light at sconce height near each corner so that the room around the table is not black.
    for i, (x, z) in enumerate((sx * 3.0, sz * 2.0) for sx in (-1, 1) for sz in (-1, 1)):
        b.add_point_light(f"fill{i}", (x, 2.4, z), (1.0, 0.85, 0.65), FILL_CANDELA)


def build() -> bytes:
    b = GltfBuilder()
    m = _materials(b)
    _room(b, m)
    _table(b, m)
    _balls(b)
    _lamps(b, m)
    add_poses_and_path(b, POSES, PATH)
    return b.to_glb()
