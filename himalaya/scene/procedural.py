"""Procedural meshes as complete Primitives (every attribute filled).

Conventions match glTF: right-handed, Y up, front faces counter-clockwise seen from
outside, u to the right and v down the image. Tangents point along +u with w = +1, so
the shader's ``cross(N, T) * w`` points along -v (up the image), as glTF normal maps
expect.
"""

from __future__ import annotations

import numpy as np

from himalaya.scene.scene_data import Primitive


def uv_sphere(radius: float = 1.0, rings: int = 32, segments: int = 64,
              material: int = -1) -> Primitive:
    """A sphere around the origin; u wraps around +Y (a seam of duplicated vertices at
    u = 0 and 1), v runs from the north pole (0) to the south pole (1)."""
    if rings < 2 or segments < 3:
        raise ValueError(f"uv_sphere needs rings >= 2 and segments >= 3 "
                         f"(got {rings}, {segments})")
    v = np.linspace(0.0, 1.0, rings + 1)
    u = np.linspace(0.0, 1.0, segments + 1)
    uu, vv = np.meshgrid(u, v)  # (rings + 1, segments + 1): rows go down the image
    theta, phi = uu * 2.0 * np.pi, vv * np.pi
    normals = np.stack([np.sin(phi) * np.sin(theta), np.cos(phi),
                        np.sin(phi) * np.cos(theta)], axis=-1).reshape(-1, 3)
    # dP/dtheta direction, written out so it stays defined at the poles
    tangents = np.stack([np.cos(theta), np.zeros_like(theta), -np.sin(theta)],
                        axis=-1).reshape(-1, 3)
    tris = _grid_triangles(rings, segments)
    # The first row's second triangle and the last row's first one have two corners on
    # a pole: zero area, so drop them.
    per_row = 2 * segments
    keep = np.ones(len(tris), dtype=bool)
    keep[1:per_row:2] = False
    keep[len(tris) - per_row::2] = False
    uv = np.stack([uu, vv], axis=-1).reshape(-1, 2)
    return _primitive(normals * radius, normals, tangents, uv, tris[keep], material)


def box(size: float | tuple[float, float, float] = 1.0, material: int = -1) -> Primitive:
    """An axis-aligned box centred on the origin: 24 vertices (flat faces), each face
    mapped to the whole [0, 1] UV square, upright when seen from outside."""
    half = np.broadcast_to(np.asarray(size, dtype=np.float64), (3,)) * 0.5
    # (normal, tangent = +u direction); up = cross(normal, tangent) = -v direction
    faces = [((1, 0, 0), (0, 0, -1)), ((-1, 0, 0), (0, 0, 1)),
             ((0, 1, 0), (1, 0, 0)), ((0, -1, 0), (1, 0, 0)),
             ((0, 0, 1), (1, 0, 0)), ((0, 0, -1), (-1, 0, 0))]
    corners = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.float64)  # grid (u, v)
    positions, normals, tangents, uvs, tris = [], [], [], [], []
    for f, (n, t) in enumerate(faces):
        n, t = np.array(n, dtype=np.float64), np.array(t, dtype=np.float64)
        up = np.cross(n, t)
        a, b = corners[:, 0] * 2 - 1, 1 - corners[:, 1] * 2  # along t, along up
        positions.append((n + a[:, None] * t + b[:, None] * up) * half)
        normals.append(np.tile(n, (4, 1)))
        tangents.append(np.tile(t, (4, 1)))
        uvs.append(corners)
        tris.append(_grid_triangles(1, 1) + 4 * f)
    return _primitive(np.concatenate(positions), np.concatenate(normals),
                      np.concatenate(tangents), np.concatenate(uvs), np.concatenate(tris),
                      material)


def plane(size: float | tuple[float, float] = 1.0, subdivisions: int = 1,
          material: int = -1) -> Primitive:
    """A square in the XZ plane facing +Y, centred on the origin, split into
    ``subdivisions`` x ``subdivisions`` quads; u along +X, v along +Z."""
    if subdivisions < 1:
        raise ValueError(f"plane needs subdivisions >= 1 (got {subdivisions})")
    sx, sz = np.broadcast_to(np.asarray(size, dtype=np.float64), (2,))
    s = np.linspace(0.0, 1.0, subdivisions + 1)
    uu, vv = np.meshgrid(s, s)
    uv = np.stack([uu, vv], axis=-1).reshape(-1, 2)
    positions = np.stack([(uv[:, 0] - 0.5) * sx, np.zeros(len(uv)), (uv[:, 1] - 0.5) * sz],
                         axis=-1)
    normals = np.tile([0.0, 1.0, 0.0], (len(uv), 1))
    tangents = np.tile([1.0, 0.0, 0.0], (len(uv), 1))
    tris = _grid_triangles(subdivisions, subdivisions)
    return _primitive(positions, normals, tangents, uv, tris, material)


def _grid_triangles(rows: int, cols: int) -> np.ndarray:
    """(2 * rows * cols, 3) triangles of a vertex grid stored row by row, rows going down
    the image (+v) and columns right (+u): counter-clockwise seen from the side where the
    image reads upright."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    tl = (r * (cols + 1) + c).reshape(-1)
    tr, bl = tl + 1, tl + cols + 1
    br = bl + 1
    return np.stack([np.stack([bl, br, tr], -1), np.stack([bl, tr, tl], -1)],
                    axis=1).reshape(-1, 3)


def _primitive(positions: np.ndarray, normals: np.ndarray, tangents: np.ndarray,
               uv: np.ndarray, tris: np.ndarray, material: int) -> Primitive:
    n = len(positions)
    return Primitive(
        positions=positions.astype(np.float32),
        normals=normals.astype(np.float32),
        tangents=np.concatenate([tangents, np.ones((n, 1))], axis=1).astype(np.float32),
        uv0=uv.astype(np.float32),
        uv1=uv.astype(np.float32),
        colors=np.ones((n, 4), dtype=np.float32),
        indices=tris.reshape(-1).astype(np.uint32),
        material=material,
    )
