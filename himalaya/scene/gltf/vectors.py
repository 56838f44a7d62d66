"""Vectorized helpers shared by normal and tangent generation (float64 throughout)."""

from __future__ import annotations

import numpy as np


def scatter_corners(tris: np.ndarray, per_tri: np.ndarray, n_vertices: int) -> np.ndarray:
    """Sum a per-triangle (T, 3) vector into each of the triangle's three vertices."""
    out = np.zeros((n_vertices, 3))
    flat = tris.reshape(-1)
    for axis in range(3):
        # bincount is much faster than np.add.at for this scatter-add
        weights = np.repeat(per_tri[:, axis], 3)
        out[:, axis] = np.bincount(flat, weights=weights, minlength=n_vertices)
    return out


def lengths(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def perpendicular(n: np.ndarray) -> np.ndarray:
    """Some unit vector perpendicular to each unit row of ``n``: the x axis projected onto
    the plane, or the y axis where n is close to x (so the projection never vanishes)."""
    axis = np.zeros_like(n)
    near_x = np.abs(n[:, 0]) >= 0.9
    axis[~near_x, 0] = 1.0
    axis[near_x, 1] = 1.0
    t = axis - n * dot_rows(n, axis)[:, None]
    return t / lengths(t)[:, None]
