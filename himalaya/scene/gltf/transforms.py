"""Node transforms: TRS and matrix forms to 4x4 float64 matrices (column vectors)."""

from __future__ import annotations

import numpy as np
import pygltflib

from himalaya.scene.gltf.errors import SceneError
from himalaya.scene.gltf.values import FLOAT32_MAX


def quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """(K, 4) quaternions (x, y, z, w) to (K, 3, 3) rotations. Normalized first, since
    quantized or hand-written quaternions are rarely exactly unit; zero ones are identity."""
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(n > 1e-12, q / np.where(n > 1e-12, n, 1.0), [0.0, 0.0, 0.0, 1.0])
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=1)


def trs_matrices(t: np.ndarray, r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(K, 4, 4) = T @ R @ S for (K, 3) translations, (K, 4) quaternions, (K, 3) scales."""
    k = len(t)
    out = np.zeros((k, 4, 4))
    out[:, :3, :3] = quaternion_matrices(r) * np.asarray(s, dtype=np.float64)[:, None, :]
    out[:, :3, 3] = t
    out[:, 3, 3] = 1.0
    return out


def local_matrix(node: pygltflib.Node, what: str) -> np.ndarray:
    if node.matrix is not None and len(node.matrix) > 0:
        m = _vector(node.matrix, 16, what, "matrix")
        return m.reshape(4, 4).T  # glTF stores matrices column-major
    t = _vector(node.translation, 3, what, "translation", (0.0, 0.0, 0.0))
    r = _vector(node.rotation, 4, what, "rotation", (0.0, 0.0, 0.0, 1.0))
    s = _vector(node.scale, 3, what, "scale", (1.0, 1.0, 1.0))
    return trs_matrices(t[None], r[None], s[None])[0]


def _vector(value: object, n: int, what: str, field: str,
            default: tuple[float, ...] | None = None) -> np.ndarray:
    if value is None and default is not None:
        return np.array(default)
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (n,) or not np.isfinite(v).all():
        raise SceneError(f"{what}: {field} must be {n} finite numbers (is {value!r})")
    if (np.abs(v) > FLOAT32_MAX).any():  # the GPU's float32 matrices would hold infinity
        raise SceneError(f"{what}: {field} must be within float32 range, |x| <= 3.4e38 "
                         f"(is {value!r})")
    return v
