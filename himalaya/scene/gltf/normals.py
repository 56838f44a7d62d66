"""Vertex normals: generated from area-weighted face normals, or repaired where a file's
normals are zero-length or not finite."""

from __future__ import annotations

import numpy as np

from himalaya.scene.gltf.vectors import lengths, scatter_corners

# Where no triangle gives a vertex a direction (unused, or only zero-area triangles).
_FALLBACK = np.array([0.0, 0.0, 1.0])
_MIN_LENGTH = 1e-8


def face_normal_sums(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Per vertex, the sum of its triangles' cross products (whose length is twice the
    area, so the sum is area-weighted). Unshared vertices get their face's normal."""
    p = positions.astype(np.float64)
    tris = indices.reshape(-1, 3)
    e1 = p[tris[:, 1]] - p[tris[:, 0]]
    e2 = p[tris[:, 2]] - p[tris[:, 0]]
    return scatter_corners(tris, np.cross(e1, e2), len(p))


def normalized_or_fallback(v: np.ndarray) -> np.ndarray:
    n = lengths(v)
    good = (n > _MIN_LENGTH) & np.isfinite(n)
    out = np.empty_like(v)
    out[good] = v[good] / n[good, None]
    out[~good] = _FALLBACK
    return out


def generate_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit normals."""
    return normalized_or_fallback(face_normal_sums(positions, indices))


def repair_normals(normals: np.ndarray, positions: np.ndarray,
                   indices: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit normals: the file's, normalized, with the unusable ones
    replaced by generated normals."""
    n = normals.astype(np.float64)
    length = lengths(n)
    bad = ~((length > _MIN_LENGTH) & np.isfinite(length))
    out = np.empty_like(n)
    out[~bad] = n[~bad] / length[~bad, None]
    if bad.any():
        out[bad] = generate_normals(positions, indices)[bad]
    return out
