"""Procedural meshes: complete, outward-facing and with tangents the generator agrees with."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.scene.gltf.tangents import generate_tangents
from himalaya.scene.procedural import box, plane, uv_sphere
from himalaya.scene.scene_data import Primitive

from .checks import assert_valid_primitive

SHAPES = {
    "sphere": lambda: uv_sphere(1.5, rings=12, segments=24),
    "box": lambda: box((1.0, 2.0, 3.0)),
    "plane": lambda: plane(4.0, subdivisions=3),
}


def face_normals(p: Primitive) -> np.ndarray:
    t = p.positions[p.indices.reshape(-1, 3)].astype(np.float64)
    return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])


@pytest.mark.parametrize("name", SHAPES)
def test_shape_is_complete_and_ccw_from_outside(name: str) -> None:
    p = SHAPES[name]()
    assert_valid_primitive(p, name)
    faces = face_normals(p)
    assert np.linalg.norm(faces, axis=1).min() > 1e-6  # no degenerate triangles
    vertex_n = p.normals[p.indices.reshape(-1, 3)].mean(axis=1)
    assert (np.einsum("ij,ij->i", faces, vertex_n) > 0).all()  # CCW = the outward side


@pytest.mark.parametrize("name", SHAPES)
def test_tangents_match_uv_generation(name: str) -> None:
    """The analytic tangents agree with the loader's generator, so both use one convention."""
    p = SHAPES[name]()
    g = generate_tangents(p.positions, p.normals.astype(np.float64), p.uv0,
                          p.indices.astype(np.int64))
    assert np.einsum("ij,ij->i", g[:, :3], p.tangents[:, :3]).min() > 0.95
    np.testing.assert_array_equal(g[:, 3], p.tangents[:, 3])


def test_sphere_geometry() -> None:
    p = uv_sphere(2.0, rings=8, segments=16)
    np.testing.assert_allclose(np.linalg.norm(p.positions, axis=1), 2.0, rtol=1e-6)
    np.testing.assert_allclose(p.normals, p.positions / 2.0, atol=1e-6)
    lo, hi = p.bounds
    np.testing.assert_allclose(lo, [-2, -2, -2], atol=1e-5)
    np.testing.assert_allclose(hi, [2, 2, 2], atol=1e-5)
    assert len(p.indices) // 3 == 2 * 8 * 16 - 2 * 16  # pole rows have one triangle per quad


def test_box_and_plane_extent() -> None:
    lo, hi = box((1.0, 2.0, 3.0)).bounds
    np.testing.assert_allclose(hi, [0.5, 1.0, 1.5])
    np.testing.assert_allclose(lo, [-0.5, -1.0, -1.5])
    p = plane(4.0, subdivisions=3)
    assert len(p.positions) == 16 and len(p.indices) == 3 * 18
    np.testing.assert_allclose(p.bounds[1], [2.0, 0.0, 2.0])
    assert (p.normals == [0, 1, 0]).all()


def test_bad_arguments() -> None:
    with pytest.raises(ValueError):
        uv_sphere(1.0, rings=1)
    with pytest.raises(ValueError):
        plane(1.0, subdivisions=0)
