"""Invariants every loaded or generated scene must satisfy."""

from __future__ import annotations

import numpy as np

from himalaya.scene.scene_data import Primitive, SceneData


def assert_valid_primitive(p: Primitive, where: str = "") -> None:
    n = len(p.positions)
    for name, shape, dtype in (("positions", (n, 3), np.float32), ("normals", (n, 3), np.float32),
                               ("tangents", (n, 4), np.float32), ("uv0", (n, 2), np.float32),
                               ("uv1", (n, 2), np.float32), ("colors", (n, 4), np.float32)):
        a = getattr(p, name)
        assert a.shape == shape and a.dtype == dtype, f"{where} {name}: {a.shape} {a.dtype}"
        assert np.isfinite(a).all(), f"{where} {name} holds NaN/Inf"
    assert p.indices.dtype == np.uint32 and p.indices.ndim == 1
    assert len(p.indices) % 3 == 0, where
    assert len(p.indices) == 0 or int(p.indices.max()) < n, where
    np.testing.assert_allclose(np.linalg.norm(p.normals, axis=1), 1.0, atol=1e-5,
                               err_msg=f"{where}: normals not unit")
    np.testing.assert_allclose(np.linalg.norm(p.tangents[:, :3], axis=1), 1.0, atol=1e-5,
                               err_msg=f"{where}: tangents not unit")
    dots = np.abs(np.einsum("ij,ij->i", p.normals, p.tangents[:, :3]))
    assert dots.max(initial=0.0) < 1e-3, f"{where}: tangents not orthogonal ({dots.max()})"
    assert np.all(np.abs(p.tangents[:, 3]) == 1.0), f"{where}: |w| != 1"


def assert_valid_scene(scene: SceneData) -> None:
    for mi, mesh in enumerate(scene.meshes):
        assert mesh.primitives, f"mesh {mi} has no primitives"
        for pi, prim in enumerate(mesh.primitives):
            assert_valid_primitive(prim, f"mesh {mi} primitive {pi}")
            assert -1 <= prim.material < len(scene.materials)
    for inst in scene.instances:
        assert 0 <= inst.mesh < len(scene.meshes)
        assert inst.transform.shape == (4, 4) and inst.transform.dtype == np.float64
        assert np.isfinite(inst.transform).all()
    for m in scene.materials:
        for ref in m.textures.values():
            assert 0 <= ref.texture < len(scene.textures)
            assert ref.texcoord in (0, 1)
    for t in scene.textures:
        assert 0 <= t.image < len(scene.images)
    for img in scene.images:
        assert img.pixels.dtype == np.uint8 and img.pixels.ndim == 3
        assert img.pixels.shape[2] == 4
        assert len(img.content_hash) >= 16
    lo, hi = scene.bounds()
    assert np.isfinite(lo).all() and np.isfinite(hi).all() and (lo <= hi).all()
