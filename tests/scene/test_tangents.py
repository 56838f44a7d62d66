"""Normal and tangent generation never yields NaN, and stays unit and orthogonal, even
for degenerate input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from himalaya.scene.gltf import load_gltf
from himalaya.scene.gltf.normals import generate_normals, repair_normals
from himalaya.scene.gltf.tangents import generate_tangents, repair_tangents

from .checks import assert_valid_primitive
from .gltf_builder import QUAD_INDICES, QUAD_POSITIONS, QUAD_UVS, GltfBuilder

IDX = QUAD_INDICES.astype(np.int64)
NORMALS = np.tile([0.0, 0.0, 1.0], (4, 1))


def assert_tangent_frame(t: np.ndarray, n: np.ndarray) -> None:
    assert np.isfinite(t).all()
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-12)
    assert np.abs(np.einsum("ij,ij->i", t[:, :3], n)).max() < 1e-9
    assert set(np.abs(t[:, 3])) == {1.0}


@pytest.mark.parametrize("uvs", [
    np.full((4, 2), 0.5),                                # all equal: zero UV area
    np.array([[0, 0], [1, 1], [2, 2], [3, 3]], float),   # collinear
    np.array([[0, 0], [1, 0], [2, 0], [3, 0]], float),   # v constant
    np.array([[0, 0], [1e-30, 0], [0, 1e-30], [0, 0]]),  # vanishingly small
])
def test_degenerate_uvs(uvs: np.ndarray) -> None:
    assert_tangent_frame(generate_tangents(QUAD_POSITIONS, NORMALS, uvs, IDX), NORMALS)


def test_tangent_fallback_for_any_normal() -> None:
    rng = np.random.default_rng(1)
    n = rng.normal(size=(1000, 3))
    n[:3] = [[1, 0, 0], [-1, 0, 0], [0, 1, 0]]  # the axes the fallback must avoid
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    tris = np.arange(999).reshape(-1, 3)
    t = generate_tangents(np.zeros((1000, 3)), n, np.zeros((1000, 2)), tris)
    assert_tangent_frame(t, n)


def test_regular_quad_tangent() -> None:
    t = generate_tangents(QUAD_POSITIONS, NORMALS, QUAD_UVS, IDX)
    np.testing.assert_allclose(t, np.tile([1.0, 0.0, 0.0, 1.0], (4, 1)), atol=1e-12)
    mirrored = QUAD_UVS * [-1.0, 1.0]  # u flipped: the tangent turns round, w flips
    t = generate_tangents(QUAD_POSITIONS, NORMALS, mirrored, IDX)
    np.testing.assert_allclose(t, np.tile([-1.0, 0.0, 0.0, -1.0], (4, 1)), atol=1e-12)


def test_normals_from_zero_area_and_unused_vertices() -> None:
    pos = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [5, 5, 5]], float)  # collinear + unused
    n = generate_normals(pos, np.array([0, 1, 2]))
    assert np.isfinite(n).all()
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)


def test_repair_keeps_good_and_replaces_bad() -> None:
    file_n = np.array([[0, 0, 2.0], [0, 0, 0], [np.nan, 0, 0], [0, 0, 1]])
    n = repair_normals(file_n, QUAD_POSITIONS, IDX)
    np.testing.assert_allclose(n, NORMALS)
    file_t = np.array([[1, 0, 0.1, -1], [0, 0, 0, 1], [0, 0, 1, 1], [np.inf, 0, 0, 0]])
    t = repair_tangents(file_t, QUAD_POSITIONS, n, QUAD_UVS, IDX)
    assert_tangent_frame(t, n)
    np.testing.assert_allclose(t[0], [1, 0, 0, -1], atol=1e-12)  # kept, orthogonalized
    np.testing.assert_allclose(t[1:, :3], np.tile([1.0, 0, 0], (3, 1)), atol=1e-12)


def test_loader_repairs_zero_normals_and_flat_uvs(tmp_path: Path) -> None:
    b = GltfBuilder()
    normals = np.array([[0, 0, 1], [0, 0, 0], [0, 0, 0], [0, 0, 1]], np.float32)
    attrs = {"POSITION": b.accessor(QUAD_POSITIONS), "NORMAL": b.accessor(normals),
             "TEXCOORD_0": b.accessor(np.full((4, 2), 0.25, np.float32)),
             "TANGENT": b.accessor(np.zeros((4, 4), np.float32))}
    b.node(mesh=b.mesh(attrs, b.accessor(QUAD_INDICES)))
    prim = load_gltf(b.write(tmp_path / "a")).meshes[0].primitives[0]
    assert_valid_primitive(prim)
    np.testing.assert_allclose(prim.normals, NORMALS, atol=1e-7)


def test_tangents_follow_the_normal_map_uv_set(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.add("images", {"uri": "n.png"})
    b.add("textures", {"source": 0})
    b.add("materials", {"normalTexture": {"index": 0, "texCoord": 1}})
    Image.new("RGB", (2, 2)).save(tmp_path / "n.png")
    swapped = QUAD_UVS[:, ::-1].copy()  # u along -Y: the tangent must follow it
    attrs = {"POSITION": b.accessor(QUAD_POSITIONS), "TEXCOORD_0": b.accessor(QUAD_UVS),
             "TEXCOORD_1": b.accessor(swapped)}
    b.node(mesh=b.mesh(attrs, b.accessor(QUAD_INDICES), material=0))
    prim = load_gltf(b.write(tmp_path / "a")).meshes[0].primitives[0]
    np.testing.assert_allclose(prim.tangents[:, :3], np.tile([0, -1.0, 0], (4, 1)), atol=1e-6)
