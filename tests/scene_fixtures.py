"""Small scenes the tests write themselves."""

import numpy as np


def quad(corner, u, v):
    """Two triangles spanning corner + [0,1]u + [0,1]v; the normal is u × v, UV (0,0) at corner."""
    corner, u, v = (np.asarray(a, np.float32) for a in (corner, u, v))
    pos = np.stack([corner, corner + u, corner + u + v, corner + v])
    n = np.cross(u, v)
    nrm = np.tile(n / np.linalg.norm(n), (4, 1))
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    return pos, nrm.astype(np.float32), uv, np.array([[0, 1, 2], [0, 2, 3]], np.uint32)


CHECKER_SRGB = (230, 25)  # bright and dark squares, sRGB bytes


def checker(n=8, px=32):
    cells = (np.add.outer(np.arange(n), np.arange(n)) % 2).astype(bool)
    img = np.where(np.kron(cells, np.ones((px, px), bool))[..., None], CHECKER_SRGB[0], CHECKER_SRGB[1])
    return np.repeat(img, 3, axis=2).astype(np.uint8)



def interior(mask):
    """The pixels of mask whose four neighbours are in it too (away from its edges)."""
    m = mask.copy()
    m[1:] &= mask[:-1]
    m[:-1] &= mask[1:]
    m[:, 1:] &= mask[:, :-1]
    m[:, :-1] &= mask[:, 1:]
    return m
