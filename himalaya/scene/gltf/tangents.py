"""Tangents from UVs: per-triangle dP/du accumulated per vertex, Gram-Schmidt against the
normal, w from the bitangent. Degenerate UVs fall back to an arbitrary perpendicular, so
the result is always finite, unit length and orthogonal to the normal.

Handedness follows glTF: the shader's bitangent is ``cross(N, T) * w`` and points towards
decreasing v (glTF's v runs down the image while a normal map's +Y is up), the same result
as MikkTSpace run on glTF UVs with the sign negated.
"""

from __future__ import annotations

import numpy as np

from himalaya.scene.gltf.vectors import dot_rows, lengths, perpendicular, scatter_corners

# A triangle's UV parallelogram counts as degenerate below this fraction of its terms.
_UV_AREA_EPS = 1e-9
# A tangent shorter than this fraction of its length before projection was (anti)parallel
# to the normal: projection leaves nothing reliable.
_PROJECTED_EPS = 1e-6


def uv_derivative_sums(positions: np.ndarray, uvs: np.ndarray,
                       indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex, the sums of dP/du and dP/dv over its triangles, each triangle weighted
    by its size (the 1/det of the UV system is replaced by its sign)."""
    p = positions.astype(np.float64)
    uv = uvs.astype(np.float64)
    tris = indices.reshape(-1, 3)
    e1 = p[tris[:, 1]] - p[tris[:, 0]]
    e2 = p[tris[:, 2]] - p[tris[:, 0]]
    d1 = uv[tris[:, 1]] - uv[tris[:, 0]]
    d2 = uv[tris[:, 2]] - uv[tris[:, 0]]
    a, b = d1[:, 0] * d2[:, 1], d2[:, 0] * d1[:, 1]
    det = a - b
    usable = np.abs(det) > _UV_AREA_EPS * (np.abs(a) + np.abs(b))
    sign = np.where(usable, np.sign(det), 0.0)[:, None]
    dp_du = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * sign
    dp_dv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * sign
    n = len(p)
    return scatter_corners(tris, dp_du, n), scatter_corners(tris, dp_dv, n)


def orthonormal_tangents(t: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gram-Schmidt ``t`` against unit ``normals``; rows where that leaves nothing usable
    get an arbitrary perpendicular. Returns the unit tangents and the rows replaced."""
    before = lengths(t)
    proj = t - normals * dot_rows(normals, t)[:, None]
    after = lengths(proj)
    bad = ~((after > _PROJECTED_EPS * before) & np.isfinite(after))
    out = np.empty_like(proj)
    out[~bad] = proj[~bad] / after[~bad, None]
    if bad.any():
        out[bad] = perpendicular(normals[bad])
    return out, bad


def generate_tangents(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
                      indices: np.ndarray) -> np.ndarray:
    """(N, 4) float64: unit xyz orthogonal to the unit ``normals``, w = +-1."""
    dp_du, dp_dv = uv_derivative_sums(positions, uvs, indices)
    t, _ = orthonormal_tangents(dp_du, normals)
    # cross(N, T) * w must point along -dP/dv (see the module docstring).
    w = np.where(dot_rows(np.cross(normals, t), dp_dv) > 0.0, -1.0, 1.0)
    return np.concatenate([t, w[:, None]], axis=1)


def repair_tangents(tangents: np.ndarray, positions: np.ndarray, normals: np.ndarray,
                    uvs: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """A file's tangents made exactly orthonormal to ``normals``; rows that are zero,
    not finite or parallel to the normal are generated from the UVs instead."""
    src = tangents.astype(np.float64)
    t, bad = orthonormal_tangents(src[:, :3], normals)
    w = np.where(src[:, 3] < 0.0, -1.0, 1.0)  # NaN and 0 read as +1
    if bad.any():
        generated = generate_tangents(positions, normals, uvs, indices)
        t[bad] = generated[bad, :3]
        w[bad] = generated[bad, 3]
    return np.concatenate([t, w[:, None]], axis=1)
