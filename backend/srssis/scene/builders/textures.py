"""Procedural textures: (H, W, 3) uint8 sRGB images from a seeded NumPy RNG.

All of them tile seamlessly (the noise lattices are periodic) and carry deliberately fine detail
down to the pixel: the renderer under test must keep texture detail at full resolution while it
samples lighting at a lower one, so blurry textures would hide exactly what it gets wrong.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw, ImageFont


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def _to_uint8(rgb: np.ndarray) -> np.ndarray:
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8)


def _color(c) -> np.ndarray:
    return np.asarray(c, dtype=np.float64).reshape(1, 1, 3)


def value_noise(h: int, w: int, cells_y: int, cells_x: int, rng: np.random.Generator) -> np.ndarray:
    """Smooth noise in [0, 1] on a periodic cells_y x cells_x lattice, so the image tiles."""
    lattice = rng.random((cells_y, cells_x))

    def axis(n: int, cells: int):
        x = np.arange(n) * cells / n
        i0 = np.floor(x).astype(int)
        f = x - i0
        return i0 % cells, (i0 + 1) % cells, f * f * (3 - 2 * f)

    y0, y1, fy = axis(h, cells_y)
    x0, x1, fx = axis(w, cells_x)
    fy, fx = fy[:, None], fx[None, :]
    top = lattice[y0][:, x0] * (1 - fx) + lattice[y0][:, x1] * fx
    bottom = lattice[y1][:, x0] * (1 - fx) + lattice[y1][:, x1] * fx
    return top * (1 - fy) + bottom * fy


def fbm(h: int, w: int, cells_y: int, cells_x: int, rng, octaves: int = 5, gain: float = 0.5) -> np.ndarray:
    """Fractal sum of value noise, normalised to [0, 1]."""
    total, amp, norm = np.zeros((h, w)), 1.0, 0.0
    for o in range(octaves):
        cy, cx = min(cells_y << o, h), min(cells_x << o, w)
        total += amp * value_noise(h, w, cy, cx, rng)
        norm += amp
        amp *= gain
    return total / norm


def _grain(h: int, w: int, rng, amount: float) -> np.ndarray:
    """Per-pixel multiplicative speckle: the finest detail a texture can have."""
    return 1.0 + amount * (rng.random((h, w)) - 0.5)


# -- patterns --------------------------------------------------------------------------------


def checkerboard(
    size: int = 512, squares: int = 8, light=(222, 216, 204), dark=(52, 48, 46), seed: int = 1
) -> np.ndarray:
    """Polished-tile checkerboard with faint grout lines and mottling inside each tile."""
    rng = _rng(seed)
    y, x = np.mgrid[0:size, 0:size]
    cell = size // squares
    parity = ((x // cell + y // cell) % 2)[..., None]
    rgb = np.where(parity == 0, _color(light), _color(dark))
    mottle = 0.9 + 0.2 * fbm(size, size, squares, squares, rng, octaves=6)
    grout = ((x % cell) < 2) | ((y % cell) < 2)
    rgb = rgb * (mottle * _grain(size, size, rng, 0.08))[..., None]
    rgb[grout] = (110, 104, 96)
    return _to_uint8(rgb)


def wood_planks(size: int = 512, planks: int = 6, base=(150, 98, 58), seed: int = 2) -> np.ndarray:
    """Floorboards running along u: staggered butt joints, per-board tone, warped grain rings
    and fibre streaks, dark gaps between boards."""
    rng = _rng(seed)
    y, x = np.mgrid[0:size, 0:size]
    row = y * planks // size
    row_top = (row * size + planks - 1) // planks  # first pixel row of each board
    local_px = y - row_top
    board_h = size / planks
    # One butt joint per row at a random position; the two boards on either side differ.
    joint = rng.integers(0, size, planks)
    board = row * 2 + (((x - joint[row]) % size) < size // 2)
    tone = 0.75 + 0.45 * rng.random(planks * 2)
    phase = rng.random(planks * 2) * 10
    warp = fbm(size, size, 16, 2, rng, octaves=4)  # stretched along u: grain follows the board
    local_y = local_px / board_h
    rings = 0.5 + 0.5 * np.sin(2 * math.pi * (3.0 * local_y + 4.0 * warp + phase[board]))
    fibres = value_noise(size, size, size // 2, 8, rng)
    shade = tone[board] * (0.78 + 0.22 * rings) * (0.9 + 0.2 * fibres) * _grain(size, size, rng, 0.1)
    rgb = _color(base) * shade[..., None]
    gap = (local_px < 2) | (((x - joint[row]) % (size // 2)) < 2)
    rgb[gap] *= 0.35
    return _to_uint8(rgb)


def blocks(
    size: int = 512,
    rows: int = 8,
    cols: int = 4,
    color=(164, 78, 52),
    mortar=(190, 184, 170),
    mortar_px: int = 5,
    jitter: float = 0.18,
    seed: int = 3,
) -> np.ndarray:
    """Running-bond masonry: per-block colour, rough surface, darker chipped edges, mortar."""
    rng = _rng(seed)
    y, x = np.mgrid[0:size, 0:size]
    bh, bw = size // rows, size // cols
    row = y // bh
    xs = (x + (row % 2) * (bw // 2)) % size
    block = row * cols + xs // bw
    # Mostly a lightness change per block with a little hue shift: real masonry varies in tone.
    tone = 1 + jitter * (2 * rng.random((rows * cols, 1)) - 1)
    tint = tone * (1 + 0.25 * jitter * (2 * rng.random((rows * cols, 3)) - 1))
    rgb = _color(color) * tint[block]
    rough = 0.8 + 0.4 * fbm(size, size, rows * 2, cols * 4, rng, octaves=6)
    rgb *= (rough * _grain(size, size, rng, 0.15))[..., None]
    # Edge darkening: distance to the block's border, in pixels.
    ey = np.minimum(y % bh, bh - 1 - y % bh)
    ex = np.minimum(xs % bw, bw - 1 - xs % bw)
    edge = np.minimum(ex, ey)
    rgb *= np.clip(0.7 + 0.3 * (edge - mortar_px) / 4.0, 0.7, 1.0)[..., None]
    in_mortar = edge < mortar_px
    mortar_rgb = _color(mortar) * (0.85 + 0.3 * rng.random((size, size)))[..., None]
    rgb = np.where(in_mortar[..., None], mortar_rgb, rgb)
    return _to_uint8(rgb)


def bricks(size: int = 512, seed: int = 3) -> np.ndarray:
    return blocks(size, rows=16, cols=4, color=(158, 72, 48), mortar=(196, 190, 178), mortar_px=3, seed=seed)


def stone_blocks(size: int = 512, seed: int = 4) -> np.ndarray:
    return blocks(
        size, rows=4, cols=2, color=(196, 182, 156), mortar=(150, 140, 124), mortar_px=3, jitter=0.1, seed=seed
    )


def wallpaper(size: int = 512, ground=(206, 196, 160), ink=(120, 60, 62), seed: int = 5) -> np.ndarray:
    """Regency stripes: wide plain bands with pinstripes, alternating with bands printed with a
    small repeating lozenge motif, on slightly fibrous paper."""
    rng = _rng(seed)
    y, x = np.mgrid[0:size, 0:size].astype(np.float64)
    period = size / 4
    band = (x % period) / period  # 0..1 across one stripe pair
    motif_band = band > 0.5
    # Lozenges: |sin| products at a pitch of 1/8 of the tile.
    k = 2 * math.pi * 8 / size
    lozenge = (np.abs(np.cos(k * x)) + np.abs(np.cos(k * y))) < 0.55
    dots = (np.cos(2 * k * x) * np.cos(2 * k * y)) > 0.85
    pin = (np.abs(band - 0.12) < 0.006) | (np.abs(band - 0.38) < 0.006) | (np.abs(band - 0.5) < 0.012)
    ink_mask = (motif_band & (lozenge | dots)) | pin
    paper = 0.93 + 0.07 * fbm(size, size, 32, 32, rng, octaves=4)
    rgb = np.where(ink_mask[..., None], _color(ink), _color(ground))
    rgb = rgb * (paper * _grain(size, size, rng, 0.06))[..., None]
    return _to_uint8(rgb)


def fabric(size: int = 512, color=(60, 86, 132), seed: int = 6) -> np.ndarray:
    """Woven upholstery: a 4-pixel over-under weave, thread-to-thread tone and mottling."""
    rng = _rng(seed)
    y, x = np.mgrid[0:size, 0:size]
    warp_up = ((x // 2 + y // 2) % 2) == 0
    thread = np.where(
        warp_up, 0.5 + 0.5 * np.sin(math.pi * (y % 2 + 0.5) / 2), 0.5 + 0.5 * np.sin(math.pi * (x % 2 + 0.5) / 2)
    )
    weave = 0.8 + 0.2 * thread + 0.08 * warp_up
    threads = 0.92 + 0.16 * value_noise(size, size, size // 4, 4, rng)
    mottle = 0.85 + 0.3 * fbm(size, size, 8, 8, rng, octaves=5)
    shade = weave * threads * mottle * _grain(size, size, rng, 0.12)
    return _to_uint8(_color(color) * shade[..., None])


def felt(size: int = 512, color=(26, 118, 64), seed: int = 7) -> np.ndarray:
    """Billiard cloth: no weave, dense isotropic fibres and faint nap streaks along u."""
    rng = _rng(seed)
    fibres = 0.88 + 0.24 * value_noise(size, size, size // 2, size // 2, rng)
    nap = 0.95 + 0.1 * value_noise(size, size, size // 4, 8, rng)
    cloud = 0.92 + 0.16 * fbm(size, size, 4, 4, rng, octaves=5)
    shade = fibres * nap * cloud * _grain(size, size, rng, 0.18)
    return _to_uint8(_color(color) * shade[..., None])


def marble(size: int = 512, base=(232, 228, 220), vein=(96, 100, 110), seed: int = 8) -> np.ndarray:
    """White marble: turbulent diagonal veins with fine cracks branching off."""
    rng = _rng(seed)
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) / size
    turb = fbm(size, size, 4, 4, rng, octaves=7)
    cracks = fbm(size, size, 16, 16, rng, octaves=4)
    # 2 diagonal periods across the tile keep the veins periodic in both directions.
    v = np.abs(np.sin(2 * math.pi * (2 * x + 2 * y) + 9.0 * turb))
    veins = 1 - v**0.25
    fine = np.clip(1 - np.abs(cracks - 0.5) * 60, 0, 1) * 0.35
    w = np.clip(veins + fine, 0, 1)[..., None]
    rgb = _color(base) * (1 - w) + _color(vein) * w
    rgb *= _grain(size, size, rng, 0.05)[..., None]
    return _to_uint8(rgb)


def plaster(size: int = 256, color=(236, 232, 224), seed: int = 9) -> np.ndarray:
    """Off-white painted plaster for ceilings: low-contrast trowel marks and speckle."""
    rng = _rng(seed)
    shade = (0.94 + 0.08 * fbm(size, size, 8, 8, rng, octaves=6)) * _grain(size, size, rng, 0.05)
    return _to_uint8(_color(color) * shade[..., None])


# -- billiard balls ------------------------------------------------------------------------------


def _number_stamp(text: str, px: int) -> np.ndarray:
    """Black numerals on white, as a float [0, 1] coverage mask of px x px."""
    img = Image.new("L", (px, px), 0)
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=int(px * 0.62))
    box = draw.textbbox((0, 0), text, font=font)
    draw.text(((px - (box[2] - box[0])) / 2 - box[0], (px - (box[3] - box[1])) / 2 - box[1]), text, fill=255, font=font)
    return np.asarray(img, dtype=np.float64) / 255


def billiard_ball(number: int, color, width: int = 512) -> np.ndarray:
    """Equirectangular ball texture (row 0 = +Y pole, u = 0 at +Z toward +X, as uv_sphere maps it):
    solid balls 1-8 coloured all over, stripes 9-15 a band on white, each with a white disc and
    its number on both sides; 0 is the plain cue ball."""
    h = width // 2
    v, u = np.mgrid[0:h, 0:width].astype(np.float64)
    theta, phi = (v + 0.5) / h * math.pi, (u + 0.5) / width * 2 * math.pi
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), np.sin(theta) * np.cos(phi)], -1)
    white = np.array([240.0, 236.0, 222.0])
    color = np.asarray(color, dtype=np.float64)
    if number == 0:
        rgb = np.broadcast_to(white, d.shape).copy()
    elif number <= 8:
        rgb = np.broadcast_to(color, d.shape).copy()
    else:
        band = np.abs(d[..., 1]) < math.sin(math.radians(32))
        rgb = np.where(band[..., None], color, white)
    if number:
        stamp = _number_stamp(str(number), 128)
        rho = math.radians(19)  # angular radius of the white disc
        for centre, right in (((1, 0, 0), (0, 0, -1)), ((-1, 0, 0), (0, 0, 1))):
            c, e1, e2 = np.array(centre, float), np.array(right, float), np.array([0.0, 1.0, 0.0])
            cos_c = d @ c
            disc = cos_c > math.cos(rho)
            rgb[disc] = white
            # Gnomonic projection onto the tangent plane at the disc centre: undistorted numerals.
            with np.errstate(divide="ignore", invalid="ignore"):
                tx, ty = (d @ e1) / cos_c, (d @ e2) / cos_c
            scale = math.tan(rho) * 1.35
            sx = np.clip(((tx / scale) * 0.5 + 0.5) * 127, 0, 127).astype(int)
            sy = np.clip(((-ty / scale) * 0.5 + 0.5) * 127, 0, 127).astype(int)
            ink = np.where(disc, stamp[sy, sx], 0.0)[..., None]
            rgb = rgb * (1 - ink) + np.array([20.0, 20.0, 24.0]) * ink
    return _to_uint8(rgb)
