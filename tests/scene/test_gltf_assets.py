"""Every sample model loads cleanly, plus the thing each model is there to exercise."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from himalaya.scene.gltf import load_gltf
from himalaya.scene.scene_data import SceneData

from .checks import assert_valid_scene

MODELS = [
    "AlphaBlendModeTest", "BoxTextured", "DamagedHelmet", "MultiUVTest",
    "NormalTangentMirrorTest", "NormalTangentTest", "OrientationTest", "Suzanne",
    "TextureCoordinateTest", "TextureSettingsTest", "TextureTransformTest", "TwoSidedPlane",
]


def model_file(assets: Path, name: str) -> Path:
    folder = assets / "gltf" / name
    files = sorted(folder.glob("*.glb")) + sorted(folder.glob("*.gltf"))
    if not files:
        pytest.skip(f"{folder} holds no glTF file")
    return files[0]


@cache
def _load_cached(path: Path) -> SceneData:
    return load_gltf(path)


def load(assets: Path, name: str) -> SceneData:
    return _load_cached(model_file(assets, name))


def test_every_asset_folder_is_covered(assets: Path) -> None:
    folders = {p.name for p in (assets / "gltf").iterdir() if p.is_dir()}
    assert folders <= set(MODELS), f"add to MODELS: {sorted(folders - set(MODELS))}"


@pytest.mark.parametrize("name", MODELS)
def test_model_loads_valid(assets: Path, name: str) -> None:
    scene = load(assets, name)
    assert scene.instances and scene.meshes
    assert scene.source.endswith(model_file(assets, name).name)
    assert_valid_scene(scene)


def test_alpha_modes(assets: Path) -> None:
    scene = load(assets, "AlphaBlendModeTest")
    by_name = {m.name: m for m in scene.materials}
    assert by_name["MatBlend"].alpha_mode == "BLEND"
    assert by_name["MatCutoff25"].alpha_mode == "MASK"
    assert by_name["MatCutoff25"].alpha_cutoff == pytest.approx(0.25)
    assert by_name["MatCutoffDefault"].alpha_cutoff == pytest.approx(0.5)
    assert by_name["MatOpaque"].alpha_mode == "OPAQUE"
    assert {"alpha_mask", "transparent"} <= scene.features()


def test_texture_transforms(assets: Path) -> None:
    scene = load(assets, "TextureTransformTest")
    by_name = {m.name: m for m in scene.materials}
    t = by_name["All"].textures["base_color"].transform
    assert t.offset == pytest.approx((-0.2, -0.1))
    assert t.rotation == pytest.approx(0.3)
    assert t.scale == pytest.approx((1.5, 1.5))
    assert by_name["Rotation"].textures["base_color"].transform.rotation == pytest.approx(
        np.pi / 8)
    assert by_name["Offset U"].textures["base_color"].transform.offset == (0.5, 0.0)
    assert by_name["Correct"].textures["base_color"].transform.matrix() == pytest.approx(
        np.eye(3))


def test_multi_uv_uses_texcoord_1(assets: Path) -> None:
    scene = load(assets, "MultiUVTest")
    refs = [r for m in scene.materials for r in m.textures.values()]
    assert any(r.texcoord == 1 for r in refs)
    prim = scene.meshes[0].primitives[0]
    assert np.ptp(prim.uv1, axis=0).min() > 0.0  # the second UV set was read, not zero-filled
    assert not np.allclose(prim.uv0, prim.uv1)


def test_generated_tangents_follow_uv_direction(assets: Path) -> None:
    """NormalTangentTest has no tangents: on flat triangles the generated tangent must be
    dP/du, and cross(N, T) * w must point along -dP/dv (glTF's v runs down the image)."""
    prim = load(assets, "NormalTangentTest").meshes[0].primitives[0]
    p, uv = prim.positions.astype(np.float64), prim.uv0.astype(np.float64)
    tris = prim.indices.reshape(-1, 3)
    e1, e2 = p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]
    d1, d2 = uv[tris[:, 1]] - uv[tris[:, 0]], uv[tris[:, 2]] - uv[tris[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    face_n = np.cross(e1, e2)
    face_n /= np.linalg.norm(face_n, axis=1, keepdims=True)
    # flat: all three vertex normals equal the face normal
    flat = np.all(np.einsum("tkj,tj->tk", prim.normals[tris], face_n) > 0.99999, axis=1)
    flat &= np.abs(det) > 1e-8
    assert flat.sum() > 10
    dp_du = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) / det[:, None]
    dp_dv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) / det[:, None]
    dp_du /= np.linalg.norm(dp_du, axis=1, keepdims=True)
    t = prim.tangents[tris[flat, 0]]
    assert np.einsum("ij,ij->i", t[:, :3], dp_du[flat]).min() > 0.99
    bitangent = np.cross(prim.normals[tris[flat, 0]], t[:, :3]) * t[:, 3:4]
    assert (np.einsum("ij,ij->i", bitangent, dp_dv[flat]) < 0).all()


def _file_accessor(path: Path, index: int) -> np.ndarray:
    """An accessor read straight from the GLB, independently of the loader."""
    g = pygltflib.GLTF2().load(str(path))
    acc = g.accessors[index]
    bv = g.bufferViews[acc.bufferView]
    width = {"VEC3": 3, "VEC4": 4}[acc.type]
    start = (bv.byteOffset or 0) + (acc.byteOffset or 0)
    data = np.frombuffer(g.binary_blob(), np.float32, acc.count * width, start)
    return data.reshape(acc.count, width)


def test_mirror_test_keeps_supplied_tangents(assets: Path) -> None:
    path = model_file(assets, "NormalTangentMirrorTest")
    g = pygltflib.GLTF2().load(str(path))
    supplied = _file_accessor(path, g.meshes[0].primitives[0].attributes.TANGENT)
    loaded = load(assets, "NormalTangentMirrorTest").meshes[0].primitives[0].tangents
    np.testing.assert_array_equal(loaded[:, 3], np.sign(supplied[:, 3]))
    assert (supplied[:, 3] < 0).any() and (supplied[:, 3] > 0).any()  # mirrored UVs
    assert np.einsum("ij,ij->i", loaded[:, :3], supplied[:, :3]).min() > 0.9999


def test_suzanne_external_bin_and_pngs(assets: Path) -> None:
    scene = load(assets, "Suzanne")
    assert len(scene.images) == 2
    assert {img.name for img in scene.images} == {"Suzanne_BaseColor.png",
                                                  "Suzanne_MetallicRoughness.png"}
    assert all(img.pixels.shape[0] > 1 and img.pixels.shape[1] > 1 for img in scene.images)
    assert scene.images[0].content_hash != scene.images[1].content_hash
    mat = scene.materials[0]
    assert {"base_color", "metallic_roughness"} <= set(mat.textures)
    assert len(scene.meshes[0].primitives[0].positions) > 1000


def test_orientation_node_transforms(assets: Path) -> None:
    scene = load(assets, "OrientationTest")
    inst = {i.name: i for i in scene.instances}
    # ArrowX1: translation (5, 0, 0), quaternion (-0.3007, 0, 0, 0.9537) = -35 deg about X
    angle = 2.0 * np.arctan2(-0.30070576071739197, 0.9537169933319092)
    m = inst["ArrowX1"].transform
    expected = np.array([5.0, np.cos(angle), np.sin(angle)])
    np.testing.assert_allclose((m @ [0.0, 1.0, 0.0, 1.0])[:3], expected, atol=1e-6)
    assert np.degrees(angle) == pytest.approx(-35.0, abs=0.01)
    # ArrowX2 uses a column-major matrix: translation in elements 12..14
    m2 = inst["ArrowX2"].transform
    np.testing.assert_allclose(m2[:3, 3], [-5.0, 0.0, 0.0])
    np.testing.assert_allclose(m2[:3, 1], [0.0, 0.9961947216654676, 0.08715572783347625])
    assert not any(i.flip_winding for i in scene.instances)


def test_two_sided_plane(assets: Path) -> None:
    scene = load(assets, "TwoSidedPlane")
    assert scene.materials[0].double_sided
    assert "double_sided" in scene.features()
    assert len(scene.images) == 3


def test_texture_settings_samplers(assets: Path) -> None:
    scene = load(assets, "TextureSettingsTest")
    wraps = {(t.sampler.wrap_s, t.sampler.wrap_t) for t in scene.textures}
    assert {"repeat", "clamp", "mirror"} <= {w for pair in wraps for w in pair}
    # minFilter NEAREST_MIPMAP_LINEAR splits into the min and mip filters
    assert all((t.sampler.min_filter, t.sampler.mip_filter) == ("nearest", "linear")
               for t in scene.textures)
    assert len(scene.images) == 3  # nine textures share three images


def test_damaged_helmet_full_pbr(assets: Path) -> None:
    scene = load(assets, "DamagedHelmet")
    assert set(scene.materials[0].textures) == {"base_color", "metallic_roughness", "normal",
                                                "occlusion", "emissive"}
    assert all(img.pixels.shape == (2048, 2048, 4) for img in scene.images)
