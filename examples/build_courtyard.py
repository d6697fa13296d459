"""Writes examples/courtyard.glb and examples/courtyard.poses.json: a small user scene (no glTF
cameras, so its poses come from the JSON file) for `srssis bench --scene FILE --poses FILE`.

    .venv/bin/python examples/build_courtyard.py
"""

import json
from pathlib import Path

import numpy as np

from srssis.scene.builders import primitives as P
from srssis.scene.builders.gltf_builder import GltfBuilder

HERE = Path(__file__).parent
POSES = {
    "entrance": {"eye": [0.0, 1.6, 4.5], "target": [0.0, 0.7, 0.0], "fov": 55.0},
    "side": {"eye": [3.8, 2.2, 1.5], "target": [-0.5, 0.5, -0.5], "fov": 50.0},
}


def _tiles(n: int = 8, px: int = 16) -> np.ndarray:
    cells = (np.add.outer(np.arange(n), np.arange(n)) % 2).astype(bool)
    big = np.kron(cells, np.ones((px, px), bool))[..., None]
    return np.where(big, np.array([200, 190, 170]), np.array([90, 80, 70])).astype(np.uint8)


def build() -> bytes:
    b = GltfBuilder()
    floor = b.add_material("tiles", (1.0, 1.0, 1.0), base_color_texture=b.add_texture(_tiles(), "tiles"))
    wall = b.add_material("plaster", (0.75, 0.72, 0.66))
    blue = b.add_material("blue", (0.1, 0.2, 0.6))
    b.add_mesh("floor", *P.plane(8, 8, n=4, uv_tile=4.0), material=floor)
    b.add_mesh("back_wall", *P.box((-4, 0, -4), (4, 3, -3.8), divisions=2), material=wall)
    b.add_mesh("left_wall", *P.box((-4, 0, -3.8), (-3.8, 3, 2), divisions=2), material=wall)
    b.add_mesh("plinth", *P.transform(P.box((-0.5, 0, -0.5), (0.5, 1.0, 0.5), divisions=2, omit=("-y",)),
                                      P.translation(-0.8, 0, -1.0) @ P.rotation_y(25)), material=blue)
    b.add_mesh("block", *P.transform(P.box((-0.4, 0, -0.4), (0.4, 0.5, 0.4), divisions=2, omit=("-y",)),
                                     P.translation(1.0, 0, 0.2)), material=wall)
    b.add_directional_light("sun", direction=(-0.5, -1.0, -0.35), color=(1.0, 0.95, 0.85), intensity_lux=3.0)
    b.add_point_light("lamp", position=(1.5, 2.2, -2.5), color=(1.0, 0.7, 0.4), intensity_candela=4.0)
    b.set_environment(constant=(0.35, 0.45, 0.6), strength=1.0)
    return b.to_glb()


if __name__ == "__main__":
    (HERE / "courtyard.glb").write_bytes(build())
    (HERE / "courtyard.poses.json").write_text(json.dumps({"poses": POSES}, indent=2) + "\n")
    print(f"wrote {HERE / 'courtyard.glb'} and {HERE / 'courtyard.poses.json'}")
