"""Vectorised mesh primitives for the procedural scenes.

A Mesh is (positions (N,3) f32, normals (N,3) f32, uvs (N,2) f32, indices (M,3) uint32), wound
counter-clockwise seen from the side its normals point to. UVs follow glTF (image row 0 at v = 0);
flat pieces put v = 0 at the far end of their "up" axis so textures read upright. Where a uv_tile
(metres per texture repeat) is given, UVs are scaled in metres so that textures keep a constant
physical size whatever the object's size; otherwise they span 0..1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np


class Mesh(NamedTuple):
    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    indices: np.ndarray

    @property
    def triangle_count(self) -> int:
        return len(self.indices)


def _mesh(positions, normals, uvs, indices) -> Mesh:
    return Mesh(
        np.ascontiguousarray(positions, dtype=np.float32),
        np.ascontiguousarray(normals, dtype=np.float32),
        np.ascontiguousarray(uvs, dtype=np.float32),
        np.ascontiguousarray(indices, dtype=np.uint32).reshape(-1, 3),
    )


def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n == 0, 1, n)


def _grid_indices(rows: int, cols: int) -> np.ndarray:
    """Two triangles per cell of a (rows+1) x (cols+1) vertex grid laid out row-major, wound so
    that the face normal is cross(d/d row, d/d col)."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = (r * (cols + 1) + c).ravel()
    b, cc, d = a + cols + 1, a + cols + 2, a + 1
    return np.concatenate([np.stack([a, b, cc], 1), np.stack([a, cc, d], 1)])


# -- combining ---------------------------------------------------------------------------------


def merge(meshes: Sequence[Mesh]) -> Mesh:
    offsets = np.cumsum([0] + [len(m.positions) for m in meshes[:-1]])
    return _mesh(
        np.concatenate([m.positions for m in meshes]),
        np.concatenate([m.normals for m in meshes]),
        np.concatenate([m.uvs for m in meshes]),
        np.concatenate([m.indices.astype(np.int64) + o for m, o in zip(meshes, offsets, strict=True)]),
    )


def transform(mesh: Mesh, matrix) -> Mesh:
    """Apply a 4x4 row-major affine matrix; normals use the inverse transpose, and a mirroring
    matrix reverses the winding so that it still agrees with the normals."""
    m = np.asarray(matrix, dtype=np.float64)
    lin = m[:3, :3]
    pos = mesh.positions.astype(np.float64) @ lin.T + m[:3, 3]
    nrm = _normalize(mesh.normals.astype(np.float64) @ np.linalg.inv(lin))
    idx = mesh.indices if np.linalg.det(lin) > 0 else mesh.indices[:, ::-1]
    return _mesh(pos, nrm, mesh.uvs, idx)


def translation(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def rotation_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    m = np.eye(4)
    m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, s, -s, c
    return m


def rotation_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    m = np.eye(4)
    m[1, 1], m[1, 2], m[2, 1], m[2, 2] = c, -s, s, c
    return m


def scaling(x: float, y: float, z: float) -> np.ndarray:
    return np.diag([x, y, z, 1.0])


# -- flat pieces -------------------------------------------------------------------------------


def quad(origin, u_axis, v_axis, nu: int = 1, nv: int = 1, uv_tile: float | None = None) -> Mesh:
    """A subdivided parallelogram origin + s*u_axis + t*v_axis (s, t in 0..1) facing
    cross(u_axis, v_axis). The texture's top row lies at the t = 1 edge."""
    o, u, v = (np.asarray(a, dtype=np.float64) for a in (origin, u_axis, v_axis))
    t, s = np.meshgrid(np.linspace(0, 1, nv + 1), np.linspace(0, 1, nu + 1), indexing="ij")
    pos = o + s.reshape(-1, 1) * u + t.reshape(-1, 1) * v
    normal = _normalize(np.cross(u, v))
    su, sv = (1.0, 1.0) if uv_tile is None else (np.linalg.norm(u) / uv_tile, np.linalg.norm(v) / uv_tile)
    uvs = np.stack([s.ravel() * su, (1 - t.ravel()) * sv], 1)
    # Grid rows run along v and columns along u, so the grid's winding faces cross(v, u): swap.
    idx = _grid_indices(nv, nu)[:, [0, 2, 1]]
    return _mesh(pos, np.broadcast_to(normal, pos.shape), uvs, idx)


def plane(size_x: float, size_z: float, y: float = 0.0, n: int = 1, uv_tile: float | None = None, down=False) -> Mesh:
    """A horizontal rectangle centred on the Y axis facing +Y (or -Y for a ceiling)."""
    nx = max(1, round(n * size_x / max(size_x, size_z)))
    nz = max(1, round(n * size_z / max(size_x, size_z)))
    if down:
        return quad((-size_x / 2, y, -size_z / 2), (size_x, 0, 0), (0, 0, size_z), nx, nz, uv_tile)
    return quad((-size_x / 2, y, size_z / 2), (size_x, 0, 0), (0, 0, -size_z), nx, nz, uv_tile)


_BOX_FACES = {
    # name: (origin corner as a 0/1 selector of (min, max) per axis, u axis, v axis); cross(u, v)
    # is the outward normal and v points up on the side faces.
    "+x": ((1, 0, 1), (0, 0, -1), (0, 1, 0)),
    "-x": ((0, 0, 0), (0, 0, 1), (0, 1, 0)),
    "+y": ((0, 1, 1), (1, 0, 0), (0, 0, -1)),
    "-y": ((0, 0, 0), (1, 0, 0), (0, 0, 1)),
    "+z": ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    "-z": ((1, 0, 0), (-1, 0, 0), (0, 1, 0)),
}


def box(
    lo,
    hi,
    inward: bool = False,
    divisions: int | None = None,
    uv_tile: float | None = None,
    omit: Sequence[str] = (),
) -> Mesh:
    """An axis-aligned box with flat per-face normals, facing out (a solid) or in (a room).
    divisions: quads along the longest edge of each face (others in proportion). omit lists faces
    by outward axis name, "+x" ... "-z"."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    size = hi - lo
    faces = []
    for name, (corner, u_dir, v_dir) in _BOX_FACES.items():
        if name in omit:
            continue
        origin = np.where(np.asarray(corner) == 1, hi, lo)
        u, v = np.asarray(u_dir) * size, np.asarray(v_dir) * size
        if inward:
            # Mirror the face along u: seen from inside, the texture then reads the right way round.
            origin, u = origin + u, -u
        lu, lv = np.linalg.norm(u), np.linalg.norm(v)
        d = divisions or 1
        nu = max(1, round(d * lu / max(lu, lv)))
        nv = max(1, round(d * lv / max(lu, lv)))
        faces.append(quad(origin, u, v, nu, nv, uv_tile))
    return merge(faces)


def room_faces(lo, hi, keep: Sequence[str], uv_tile: float | None = None, divisions: int = 16) -> Mesh:
    """Some inward faces of a room's box (floor "-y", ceiling "+y", walls), so that each surface
    can carry its own material."""
    return box(lo, hi, inward=True, divisions=divisions, uv_tile=uv_tile, omit=[f for f in _BOX_FACES if f not in keep])


def centered_box(center, size, **kwargs) -> Mesh:
    c, s = np.asarray(center, dtype=np.float64), np.asarray(size, dtype=np.float64) / 2
    return box(c - s, c + s, **kwargs)


# -- surfaces of revolution --------------------------------------------------------------------


def lathe(
    radius: np.ndarray,
    height: np.ndarray,
    segments: int,
    normals2d: np.ndarray | None = None,
    uv_tile: float | None = None,
    arc: tuple[float, float] = (0.0, 2 * math.pi),
) -> Mesh:
    """Revolve a profile (radius[k], height[k]) about +Y (phi = 0 at +Z, toward +X).

    The surface faces (-dy, dr) in the (r, y) plane for a profile step (dr, dy): run an outer wall
    top to bottom and a top cap from the centre outward. normals2d (K,2) are the (r, y) normal
    components, estimated from the profile when omitted (pass them where the profile has sharp
    corners or an analytic normal). Points on the axis produce no degenerate triangles. u runs
    around (0..1, or metres along the largest circumference over uv_tile), v along the profile's
    arc length."""
    r = np.asarray(radius, dtype=np.float64)
    y = np.asarray(height, dtype=np.float64)
    k = len(r)
    if normals2d is None:
        dr, dy = np.gradient(r), np.gradient(y)
        normals2d = np.stack([-dy, dr], 1)
    n2 = _normalize(np.asarray(normals2d, dtype=np.float64))
    phi = np.linspace(arc[0], arc[1], segments + 1)
    sp, cp = np.sin(phi), np.cos(phi)
    pos = np.stack(
        [r[:, None] * sp[None, :], np.broadcast_to(y[:, None], (k, segments + 1)), r[:, None] * cp[None, :]], -1
    ).reshape(-1, 3)
    nrm = np.stack(
        [n2[:, :1] * sp[None, :], np.broadcast_to(n2[:, 1:], (k, segments + 1)), n2[:, :1] * cp[None, :]], -1
    ).reshape(-1, 3)
    arclen = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r), np.diff(y)))])
    if uv_tile is None:
        u = (phi - arc[0]) / (arc[1] - arc[0])
        v = arclen / max(arclen[-1], 1e-12)
    else:
        u = (phi - arc[0]) * r.max() / uv_tile
        v = arclen / uv_tile
    uvs = np.stack(np.broadcast_arrays(u[None, :], v[:, None]), -1).reshape(-1, 2)
    idx = _grid_indices(k - 1, segments)
    # First half of _grid_indices is (a, b, c) with a on row k, b, c on row k+1; second (a, c, d).
    n_cells = (k - 1) * segments
    row = np.repeat(np.arange(k - 1), segments)
    keep_abc = r[row + 1] != 0  # b and c coincide on the axis
    keep_acd = r[row] != 0  # a and d coincide on the axis
    idx = np.concatenate([idx[:n_cells][keep_abc], idx[n_cells:][keep_acd]])
    return _mesh(pos, nrm, uvs, idx)


def sphere_tessellation(triangles: int) -> tuple[int, int]:
    """(n_lat, n_lon) with n_lon = 2 n_lat giving at least `triangles` triangles."""
    # A UV sphere has 2 n_lon (n_lat - 1) triangles: solve 4 n^2 - 4 n = T.
    n = math.ceil((1 + math.sqrt(1 + triangles)) / 2)
    return n, 2 * n


def uv_sphere(
    radius: float, n_lat: int = 16, n_lon: int = 32, center=(0.0, 0.0, 0.0), triangles: int | None = None
) -> Mesh:
    """A latitude-longitude sphere; v = 0 at the north pole (+Y), u = 0 at +Z going toward +X,
    so an equirectangular image maps upright. triangles, if given, overrides n_lat / n_lon."""
    if triangles is not None:
        n_lat, n_lon = sphere_tessellation(triangles)
    theta = np.linspace(0, math.pi, n_lat + 1)
    s, c = np.sin(theta), np.cos(theta)
    s[[0, -1]] = 0.0  # exact zeros so that the poles are recognised as on the axis
    mesh = lathe(radius * s, radius * c, n_lon, normals2d=np.stack([s, c], 1))
    return transform(mesh, translation(*center)) if np.any(center) else mesh


def cylinder(
    radius: float,
    y0: float,
    y1: float,
    segments: int = 32,
    rings: int = 1,
    caps: bool = True,
    radius_top: float | None = None,
    inward: bool = False,
    uv_tile: float | None = None,
) -> Mesh:
    """A cylinder about the Y axis from y0 to y1 (a cone frustum when radius_top differs), with
    optional flat caps; inward turns it into a tube seen from inside."""
    rt = radius if radius_top is None else radius_top
    t = np.linspace(0, 1, rings + 1)
    r, y = rt + (radius - rt) * t, y1 + (y0 - y1) * t  # top to bottom
    side_n = np.broadcast_to([y1 - y0, radius - rt], (rings + 1, 2))
    parts = [lathe(r, y, segments, normals2d=side_n, uv_tile=uv_tile)]
    if caps:
        if rt > 0:
            parts.append(disc(rt, y1, segments, uv_tile=uv_tile))
        if radius > 0:
            parts.append(disc(radius, y0, segments, facing_up=False, uv_tile=uv_tile))
    mesh = merge(parts)
    return flip(mesh) if inward else mesh


def disc(radius: float, y: float = 0.0, segments: int = 32, facing_up: bool = True, uv_tile=None) -> Mesh:
    """A flat disc about the Y axis at height y (a cap, a pocket, a lamp shade's crown)."""
    # Centre outward faces up in lathe's convention, rim inward faces down.
    r = np.array([0.0, radius]) if facing_up else np.array([radius, 0.0])
    n = np.array([[0.0, 1.0]] * 2) if facing_up else np.array([[0.0, -1.0]] * 2)
    return lathe(r, np.array([y, y]), segments, n, uv_tile)


def torus(major: float, minor: float, y: float = 0.0, n_major: int = 48, n_minor: int = 16, uv_tile=None) -> Mesh:
    """A ring about the Y axis (a moulding round a column, a pocket's rim)."""
    alpha = np.linspace(2 * math.pi, 0, n_minor + 1)  # clockwise in (r, y) so the outside is on the left
    ca, sa = np.cos(alpha), np.sin(alpha)
    return lathe(major + minor * ca, y + minor * sa, n_major, normals2d=np.stack([ca, sa], 1), uv_tile=uv_tile)


def fluted_shaft(
    radius: float,
    y0: float,
    y1: float,
    flutes: int = 20,
    depth: float = 0.06,
    segments: int = 160,
    rings: int = 12,
    uv_tile: float | None = None,
) -> Mesh:
    """A column shaft from y0 to y1 with rounded vertical grooves,
    r(phi) = R (1 - depth sin^2(flutes phi / 2)), and analytic normals (r e_r - r' e_phi) so that
    the grooves shade smoothly however coarse the rings are."""
    phi = np.linspace(0, 2 * math.pi, segments + 1)
    w = np.cos(flutes * phi / 2)
    g, dg = w**2, -flutes * w * np.sin(flutes * phi / 2)
    r, dr = radius * (1 - depth * (1 - g)), radius * depth * dg
    sp, cp = np.sin(phi), np.cos(phi)
    # e_r = (sin, 0, cos), e_phi = (cos, 0, -sin)
    nx, nz = r * sp - dr * cp, r * cp + dr * sp
    ring_n = _normalize(np.stack([nx, np.zeros_like(nx), nz], 1))
    y = np.linspace(y1, y0, rings + 1)
    pos = np.stack(np.broadcast_arrays((r * sp)[None, :], y[:, None], (r * cp)[None, :]), -1).reshape(-1, 3)
    nrm = np.broadcast_to(ring_n[None], (rings + 1, segments + 1, 3)).reshape(-1, 3)
    su, sv = (1.0, 1.0 / (y1 - y0)) if uv_tile is None else (2 * math.pi * radius / uv_tile, 1.0 / uv_tile)
    u = phi / (2 * math.pi) * su
    v = (y1 - y) * sv
    uvs = np.stack(np.broadcast_arrays(u[None, :], v[:, None]), -1).reshape(-1, 2)
    return _mesh(pos, nrm, uvs, _grid_indices(rings, segments))


def flip(mesh: Mesh) -> Mesh:
    """The same surface facing the other way."""
    return _mesh(mesh.positions, -mesh.normals, mesh.uvs, mesh.indices[:, ::-1])


# -- arches ------------------------------------------------------------------------------------


def arch(
    half_width: float,
    radius: float,
    height: float,
    depth: float,
    segments: int = 64,
    depth_segments: int = 4,
    uv_tile: float | None = None,
) -> Mesh:
    """A solid panel [-half_width, half_width] x [0, height] x [-depth/2, depth/2] with a
    semicircular opening of `radius` springing from y = 0 (one bay of an arcade: columns stand
    under x = +-half_width). Faces: front/back spandrels, the curved soffit (intrados), the top,
    the two springing ledges at y = 0 and the two end faces."""
    if not 0 < radius < half_width or height <= radius:
        raise ValueError("arch needs 0 < radius < half_width and height > radius")
    a, h, dz = half_width, height, depth / 2
    theta = np.linspace(0, math.pi, segments + 1)
    inner = np.stack([radius * np.cos(theta), radius * np.sin(theta)], 1)
    outer = _rectangle_outline(a, h, segments + 1)
    tile = uv_tile or max(2 * a, h)

    def spandrel(z: float, facing: float) -> Mesh:
        ring = np.concatenate([inner, outer])  # inner[i] pairs with outer[i]
        pos = np.column_stack([ring, np.full(len(ring), z)])
        n = segments + 1
        i = np.arange(segments)
        # Inner runs counter-clockwise (seen from +z) from (r, 0) to (-r, 0), outer likewise.
        tri = np.concatenate([np.stack([i, n + i, n + i + 1], 1), np.stack([i, n + i + 1, i + 1], 1)])
        if facing < 0:
            tri = tri[:, ::-1]
        u = (ring[:, 0] + a) / tile if facing > 0 else (a - ring[:, 0]) / tile
        uvs = np.stack([u, (h - ring[:, 1]) / tile], 1)
        return _mesh(pos, np.broadcast_to([0, 0, facing], pos.shape), uvs, tri)

    # Soffit: rows along the depth, columns along theta; normals point at the arch's axis.
    zs = np.linspace(-dz, dz, depth_segments + 1)
    sp = np.broadcast_to(inner[None], (depth_segments + 1, segments + 1, 2))
    pos = np.concatenate([sp, np.broadcast_to(zs[:, None, None], (depth_segments + 1, segments + 1, 1))], -1)
    nrm = np.concatenate([-sp / radius, np.zeros((depth_segments + 1, segments + 1, 1))], -1)
    arc = theta * radius
    uvs = np.stack(np.broadcast_arrays(arc[None, :] / tile, (dz - zs)[:, None] / tile), -1)
    # Rows go toward +z, columns counter-clockwise: cross(+z, tangent) faces the axis.
    soffit = _mesh(pos.reshape(-1, 3), nrm.reshape(-1, 3), uvs.reshape(-1, 2), _grid_indices(depth_segments, segments))

    flats = [
        quad((-a, h, dz), (2 * a, 0, 0), (0, 0, -depth), uv_tile=tile),  # top
        quad((radius, 0, dz), (0, 0, -depth), (a - radius, 0, 0), uv_tile=tile),  # ledges
        quad((-a, 0, dz), (0, 0, -depth), (a - radius, 0, 0), uv_tile=tile),
        quad((a, 0, dz), (0, 0, -depth), (0, h, 0), uv_tile=tile),  # ends
        quad((-a, 0, -dz), (0, 0, depth), (0, h, 0), uv_tile=tile),
    ]
    return merge([spandrel(dz, 1.0), spandrel(-dz, -1.0), soffit] + flats)


def _rectangle_outline(a: float, h: float, n: int) -> np.ndarray:
    """n points along (a, 0) -> (a, h) -> (-a, h) -> (-a, 0), hitting both top corners exactly,
    so that a fan from a semicircle to it covers the whole spandrel."""
    lengths = np.array([h, 2 * a, h])
    counts = np.maximum(1, np.round((n - 1) * lengths / lengths.sum()).astype(int))
    counts[1] = n - 1 - counts[0] - counts[2]
    right = np.stack([np.full(counts[0], a), np.linspace(0, h, counts[0], endpoint=False)], 1)
    top = np.stack([np.linspace(a, -a, counts[1], endpoint=False), np.full(counts[1], h)], 1)
    left = np.stack([np.full(counts[2] + 1, -a), np.linspace(h, 0, counts[2] + 1)], 1)
    return np.concatenate([right, top, left])
