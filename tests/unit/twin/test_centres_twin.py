"""The twin of the MSAA pass over centre-shaded colours (srssis.twin.centres): which centre's
colour a fragment takes, on planes, steps, another material, an atlas seam and thin geometry."""

import numpy as np

from srssis.twin.centres import HIDDEN, NEIGHBOUR, OWN, SHADE, Fragments, resolve, surface_key

H, W = 6, 8
TOLERANCE = (0.002, 0.25, 0.5, 0.9)


def plane(a: float, bx: float = 0.0, by: float = 0.0, shift=(0.0, 0.0), material: float = 1.0, uv0=(0.0, 0.0), normal=(0.0, 0.0, 1.0)) -> Fragments:
    """A plane's fragments at pixel centres (shifted by a fraction of a pixel): inverse depth
    a + bx x + by y, uv 0.01 per pixel along x and y from uv0."""
    y, x = np.mgrid[0:H, 0:W].astype(np.float64)
    x, y = x + shift[0], y + shift[1]
    full = lambda v: np.full((H, W), v)  # noqa: E731
    return Fragments(inverse=a + bx * x + by * y, dinv=np.stack([full(bx), full(by)], -1),
                     uv=np.stack([uv0[0] + 0.01 * x, uv0[1] + 0.01 * y], -1),
                     duv_dx=np.stack([full(0.01), full(0.0)], -1), duv_dy=np.stack([full(0.0), full(0.01)], -1), ids=full(material),
                     normal=np.broadcast_to(np.asarray(normal, np.float64) / np.linalg.norm(normal), (H, W, 3)))


def surface(f: Fragments, drawn=None) -> np.ndarray:
    """What centres record of these fragments' surface (u, v, id, inverse depth), 0 where not drawn."""
    s = np.concatenate([f.uv, surface_key(f.ids, f.normal)[..., None], f.inverse[..., None]], -1)
    return s if drawn is None else np.where(drawn[..., None], s, 0.0)


def where(mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(mask[..., None], a, b)


def columns(first: int) -> np.ndarray:
    return np.broadcast_to(np.arange(W) < first, (H, W))


def test_a_plane_takes_its_own_centre_even_off_centre():
    centres = surface(plane(0.5, 0.004, -0.002))
    f = plane(0.5, 0.004, -0.002, shift=(0.2, 0.1))  # depth off by 0.001 of 0.0025 allowed, uv by 0.002 of 0.005
    offset, how, light = resolve(f, centres, TOLERANCE)
    assert (how == OWN).all() and (offset == 0).all()


def test_an_edges_far_side_takes_the_neighbour_that_saw_it():
    """A wall (inverse depth 0.2) with a box in front (0.5) over columns 0..3: the wall's fragments
    in column 3, behind the box's centres, take column 4's colour; the box's in column 4 take 3's."""
    wall, box = plane(0.2), plane(0.5, material=2)
    centres = where(columns(4), surface(box), surface(wall))
    offset, how, light = resolve(wall, centres, TOLERANCE)
    assert (how[:, 3] == NEIGHBOUR).all() and (offset[:, 3] == (1, 0)).all()
    assert (how[:, 4:] == OWN).all()
    assert (how[:, :3] == HIDDEN).all()  # behind the box, seen by no centre around them
    offset, how, light = resolve(box, centres, TOLERANCE)
    assert (how[:, 4] == NEIGHBOUR).all() and (offset[:, 4] == (-1, 0)).all()
    assert (how[:, 5:] == SHADE).all()  # in front of the wall's centres, seen by none
    box_far = plane(0.5, material=2)
    box_far.ids[:] = 3  # another material at the box's depth: lit by the box's centre nearest its plane
    centres[:, 2] = surface(plane(0.49, material=2))[:, 2]
    offset, how, light = resolve(box_far, centres, TOLERANCE)
    assert (how[:, 3] == SHADE).all() and (light[:, 3] == 0).all()  # own centre exact (0.5), before column 2's 0.49
    assert (light[:, 4] == (-1, 0)).all() and (light[:, 5] == 0).all()  # column 3's box, then the wall's own


def test_another_material_an_atlas_seam_or_another_normal_is_another_surface():
    """A lamp's panel flush with the ceiling, a seam where the uv jumps on one plane, and a wall
    meeting it at 45 degrees along a line: the far
    side's fragments take the neighbour on their side, or are shaded again, never the other's colour."""
    ceiling, panel = plane(0.4), plane(0.4, material=2)
    corner = plane(0.4, normal=(1.0, 0.0, 1.0))  # a wall at 45 degrees, meeting it in a line
    for other in (panel, plane(0.4, uv0=(0.5, 0.0)), corner):
        centres = where(columns(4), surface(other), surface(ceiling))
        offset, how, light = resolve(ceiling, centres, TOLERANCE)
        assert (how[:, 4:] == OWN).all()
        assert (how[:, 3] == NEIGHBOUR).all() and (offset[:, 3] == (1, 0)).all()
        assert (how[:, :3] == SHADE).all()  # level with the other surface, not behind it: no centre saw it
        assert (light[:, :3] == 0).all()  # lit by their own centre: the nearest to their plane, whatever its material
        assert (light[:, 3] == (1, 0)).all()  # by the one that saw them


def test_the_best_prediction_wins_and_ties_go_to_the_first_in_the_search_order():
    f = plane(0.3)
    centres = surface(plane(0.9, material=2))  # something else everywhere
    mine = surface(f)
    centres[2, 3] = mine[2, 3] + [0, 0, 0, 0.0005]  # the (−1, −1) neighbour of (x 4, y 3) (rows bottom-up)
    centres[4, 5] = mine[4, 5] + [0, 0, 0, 0.0001]  # its (+1, +1) neighbour, closer
    offset, how, light = resolve(f, centres, TOLERANCE)
    assert how[3, 4] == NEIGHBOUR and tuple(offset[3, 4]) == (1, 1)
    centres[4, 5, 3] = centres[2, 3, 3]
    offset, how, light = resolve(f, centres, TOLERANCE)
    assert tuple(offset[3, 4]) == (1, 1)  # a tie: NEIGHBOURS has (1, 1) before (-1, -1)
    centres[3, 5] = mine[3, 5] + [0, 0, 0, 0.0005]  # an edge-adjacent one comes before both diagonals
    offset, how, light = resolve(f, centres, TOLERANCE)
    assert tuple(offset[3, 4]) == (1, 0)


def test_nothing_seen_and_out_of_tolerance():
    f = plane(0.3)
    offset, how, light = resolve(f, np.zeros((H, W, 4)), TOLERANCE)
    assert (how == SHADE).all()  # a sky: no centre saw anything
    no_slope = (0.002, 0.0, 0.5, 0.9)
    for scale, expected in ((0.997, SHADE), (1.003, HIDDEN), (1.001, OWN)):
        centres = surface(plane(0.3 * scale))  # farther: not its surface, and not in front of it; nearer: behind it
        offset, how, light = resolve(f, centres, no_slope)
        assert (how == expected).all(), scale


def test_the_key_holds_the_material_and_an_8_bit_normal():
    rng = np.random.default_rng(1)
    normal = rng.normal(size=(50, 3))
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    ids = rng.integers(1, 300, 50).astype(np.float64)
    key = surface_key(ids, normal)
    assert (key == np.floor(key)).all() and (key < 2 ** 24).all()
    assert (np.floor(key / 65536) == ids % 256).all()
