"""The client's albedo integrated over each pixel's footprint (web/shaders/footprint.glsl) against
the analytic pixel average of a high-frequency checker: a wall seen square-on, so each pixel's
footprint is a UV rectangle and the box average of the bilinear texture over it is exact
(srssis.twin.footprint.box_average). One hardware lookup per pixel blurs or aliases the checker
and fails a bound that the footprint taps meet."""

import math

import numpy as np
import pytest

from srssis.bench.client import open_client, read_buffer
from srssis.camera import Camera
from srssis.scene.builders.gltf_builder import GltfBuilder
from srssis.stream.display import srgb8
from srssis.twin.footprint import MipTexture, box_average

SIZE = 256
TEXELS = 128  # the checker texture: 2-texel squares
WALL = 2.0  # metres, centred on the origin in the plane z = 0, facing +z
DISTANCE = 2.0


def _checker() -> np.ndarray:
    y, x = np.mgrid[0:TEXELS, 0:TEXELS]
    cells = ((x // 2 + y // 2) % 2).astype(bool)
    return np.where(cells[..., None], 235, 20).repeat(3, axis=2).astype(np.uint8)


REPEATS = (6.5, 2.6)  # across the wall: 3.25 and 1.3 texels per pixel
SPACING = 10.0  # metres between the walls (one wall per repeat count, along x)
BOUND = 4.5  # RMS of the sRGB levels (0–255); measured: taps 1.6 and 3.5, one tap 7.1 and 13.9


def _scene() -> bytes:
    b = GltfBuilder()
    mat = b.add_material("checker", base_color=(1, 1, 1), base_color_texture=b.add_texture(_checker(), "checker"))
    h = WALL / 2
    for k, repeats in enumerate(REPEATS):
        x = k * SPACING
        pos = np.array([[x - h, -h, 0], [x + h, -h, 0], [x + h, h, 0], [x - h, h, 0]], np.float32)
        uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32) * repeats
        b.add_mesh(f"wall{k}", pos, np.tile([0, 0, 1], (4, 1)).astype(np.float32), uv,
                   np.array([[0, 1, 2], [0, 2, 3]], np.uint32), mat)
    b.add_point_light("lamp", (0, 0, 1.5), (1, 1, 1), 5.0)
    return b.to_glb()


def _camera(k: int) -> Camera:
    fov = 2 * math.degrees(math.atan(0.45 * WALL / DISTANCE))  # the wall overfills the view
    return Camera.look_at((k * SPACING, 0.0, DISTANCE), (k * SPACING, 0.0, 0.0), fov=fov, aspect=1.0)


def _analytic(camera: Camera, repeats: float) -> np.ndarray:
    """Each window pixel's (rows bottom-up) exact mean albedo: its footprint on the wall, in UV."""
    half = DISTANCE * math.tan(math.radians(camera.fov) / 2)  # wall metres from the centre to the view's edge
    edges = (np.arange(SIZE + 1) / SIZE * 2 - 1) * half  # window x (or y) edge → wall metres
    uv = (edges + WALL / 2) / WALL * repeats
    u0, v0 = np.meshgrid(uv[:-1], uv[:-1])
    u1, v1 = np.meshgrid(uv[1:], uv[1:])
    level = MipTexture.from_srgb(_checker()).levels[0]
    return box_average(level, u0, u1, v0, v1).reshape(SIZE, SIZE, 3)


@pytest.fixture(scope="module")
def checker_page(browser, tmp_path_factory):
    from srssis.bench.harness import running_server

    folder = tmp_path_factory.mktemp("checker")
    path = folder / "checker.glb"
    path.write_bytes(_scene())
    with running_server(folder / "serve.log", "--scene", str(path)) as url:
        p = browser.new_page()
        open_client(p, url, scene=path.stem, width=SIZE, height=SIZE, msaa=0)
        yield p
        p.close()


def _rms_levels(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((srgb8(a).astype(float) - srgb8(b).astype(float)) ** 2)))


@pytest.mark.parametrize("k", range(len(REPEATS)))
def test_albedo_is_the_pixel_average_of_a_fine_checker(checker_page, k):
    page = checker_page
    camera = _camera(k)
    expected = _analytic(camera, REPEATS[k])
    page.evaluate("(c) => window.srssis.setCamera(c)", camera.model_dump())
    defaults = page.evaluate("() => window.srssis.setOptions({})")
    taps = read_buffer(page, "albedo")[..., :3]
    covered = read_buffer(page, "position")[..., 3] > 0.5
    page.evaluate("() => window.srssis.setOptions({texture_taps: 1})")
    one = read_buffer(page, "albedo")[..., :3]
    page.evaluate("(n) => window.srssis.setOptions({texture_taps: n})", defaults["texture_taps"])
    assert covered.all()
    footprint_rms, one_rms = _rms_levels(taps, expected), _rms_levels(one, expected)
    mean_error = float(np.abs(taps.mean((0, 1)) - expected.mean((0, 1))).max())
    print(f"checker, {REPEATS[k] * TEXELS / SIZE:.2f} texels per pixel: footprint taps {footprint_rms:.2f}, "
          f"one tap {one_rms:.2f} sRGB levels RMS; mean error {mean_error:.4f}")
    assert mean_error < 0.01
    assert footprint_rms <= BOUND < one_rms  # one lookup per pixel fails the bound the taps meet
