"""Loader features checked on small files written by the test."""

from __future__ import annotations

import base64
import io
import logging
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from himalaya.scene.gltf import load_gltf

from .checks import assert_valid_scene
from .gltf_builder import QUAD_INDICES, QUAD_POSITIONS, QUAD_UVS, GltfBuilder


def png_bytes(mode: str = "RGB", size: tuple[int, int] = (4, 2)) -> bytes:
    out = io.BytesIO()
    Image.new(mode, size, color=(10, 20, 30) if mode == "RGB" else 7).save(out, "PNG")
    return out.getvalue()


def only_primitive(path: Path):
    scene = load_gltf(path)
    assert_valid_scene(scene)
    return scene.meshes[0].primitives[0]


def test_missing_attributes_are_filled(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.node(mesh=b.quad_mesh(uvs=False))
    p = only_primitive(b.write(tmp_path / "a"))
    np.testing.assert_allclose(p.normals, np.tile([0.0, 0.0, 1.0], (4, 1)))
    assert (p.uv0 == 0).all() and (p.uv1 == 0).all() and (p.colors == 1).all()
    assert p.material == -1
    assert not p.uv1_from_file  # zeros are no lightmap UV set: the bake unwraps it
    np.testing.assert_array_equal(p.indices, QUAD_INDICES)


@pytest.mark.parametrize("layout", ["datauri", "glb"])
def test_embedded_buffers(tmp_path: Path, layout: str) -> None:
    b = GltfBuilder()
    b.node(mesh=b.quad_mesh())
    path = b.write(tmp_path / "a", layout=layout)
    assert not (tmp_path / "a.bin").exists()
    np.testing.assert_allclose(only_primitive(path).positions, QUAD_POSITIONS)


def test_images_from_data_uri_and_buffer_view(tmp_path: Path) -> None:
    b = GltfBuilder()
    uri = "data:image/png;base64," + base64.b64encode(png_bytes("L")).decode()
    b.add("images", {"uri": uri})
    b.add("images", {"bufferView": b.view(png_bytes("RGB")), "mimeType": "image/png",
                     "name": "embedded"})
    b.add("images", {"uri": "never-read.png"})  # referenced by no texture: not decoded
    b.add("samplers", {"magFilter": 9728, "minFilter": 9985, "wrapS": 33071, "wrapT": 33648})
    b.add("textures", {"source": 0, "sampler": 0})
    b.add("textures", {"source": 1})
    b.add("materials", {"occlusionTexture": {"index": 0, "strength": 0.25},
                        "normalTexture": {"index": 1, "scale": 2.0}})
    b.node(mesh=b.quad_mesh(material=0))
    scene = load_gltf(b.write(tmp_path / "a", layout="glb"))
    assert len(scene.images) == 2
    grey, rgb = (scene.images[t.image] for t in scene.textures)
    assert grey.pixels.shape == (2, 4, 4) and (grey.pixels[..., :3] == 7).all()
    assert (grey.pixels[..., 3] == 255).all()
    assert (rgb.pixels[0, 0] == [10, 20, 30, 255]).all() and rgb.name == "embedded"
    s = scene.textures[0].sampler
    assert (s.mag_filter, s.min_filter, s.mip_filter, s.wrap_s, s.wrap_t) == (
        "nearest", "linear", "nearest", "clamp", "mirror")
    assert scene.textures[1].sampler.mip_filter == "linear"  # no sampler: defaults
    m = scene.materials[0]
    assert m.occlusion_strength == 0.25 and m.normal_scale == 2.0


def test_sparse_accessor(tmp_path: Path) -> None:
    b = GltfBuilder()
    pos = b.accessor(QUAD_POSITIONS)
    b.doc["accessors"][pos]["sparse"] = {
        "count": 2,
        "indices": {"bufferView": b.view(np.array([1, 3], np.uint8).tobytes()),
                    "componentType": 5121},
        "values": {"bufferView": b.view(np.array([[2, 0, 0], [0, 2, 0]], np.float32).tobytes())},
    }
    # A sparse accessor without a bufferView starts from zeros.
    uv = b.add("accessors", {"componentType": 5126, "count": 4, "type": "VEC2", "sparse": {
        "count": 1,
        "indices": {"bufferView": b.view(np.array([2], np.uint16).tobytes()),
                    "componentType": 5123},
        "values": {"bufferView": b.view(np.array([0.5, 0.25], np.float32).tobytes())},
    }})
    b.node(mesh=b.mesh({"POSITION": pos, "TEXCOORD_0": uv}, b.accessor(QUAD_INDICES)))
    p = only_primitive(b.write(tmp_path / "a"))
    np.testing.assert_allclose(p.positions, [[0, 0, 0], [2, 0, 0], [1, 1, 0], [0, 2, 0]])
    np.testing.assert_allclose(p.uv0, [[0, 0], [0, 0], [0.5, 0.25], [0, 0]])


def test_a_file_texcoord_1_is_marked_as_brought(tmp_path: Path) -> None:
    b = GltfBuilder()
    uv1 = b.accessor(QUAD_UVS * 0.5)
    b.node(mesh=b.mesh({"POSITION": b.accessor(QUAD_POSITIONS), "TEXCOORD_1": uv1},
                       b.accessor(QUAD_INDICES)))
    p = only_primitive(b.write(tmp_path / "a"))
    assert p.uv1_from_file
    np.testing.assert_allclose(p.uv1, QUAD_UVS * 0.5)


def test_interleaved_normalized_and_quantized(tmp_path: Path) -> None:
    """byteStride, normalized ubyte COLOR_0 (vec3), normalized ushort UVs and integer
    positions (KHR_mesh_quantization)."""
    b = GltfBuilder()
    record = np.dtype([("pos", "<i2", 3), ("pad", "<i2"), ("uv", "<u2", 2),
                       ("color", "u1", 3), ("pad2", "u1")])
    data = np.zeros(4, record)
    data["pos"] = QUAD_POSITIONS * 3
    data["uv"] = QUAD_UVS * 65535
    data["color"] = [[255, 0, 0], [0, 255, 0], [0, 0, 255], [51, 51, 51]]
    view = b.view(data.tobytes(), stride=record.itemsize)
    attrs = {}
    for name, offset, ctype, type_, norm in (("POSITION", 0, 5122, "VEC3", False),
                                             ("TEXCOORD_0", 8, 5123, "VEC2", True),
                                             ("COLOR_0", 12, 5121, "VEC3", True)):
        attrs[name] = b.add("accessors", {"bufferView": view, "byteOffset": offset,
                                          "componentType": ctype, "count": 4, "type": type_,
                                          "normalized": norm})
    b.doc["extensionsUsed"] = b.doc["extensionsRequired"] = ["KHR_mesh_quantization"]
    b.node(mesh=b.mesh(attrs, b.accessor(QUAD_INDICES)))
    p = only_primitive(b.write(tmp_path / "a"))
    np.testing.assert_allclose(p.positions, QUAD_POSITIONS * 3)
    np.testing.assert_allclose(p.uv0, QUAD_UVS)
    np.testing.assert_allclose(p.colors, [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1],
                                          [0.2, 0.2, 0.2, 1]])
    np.testing.assert_allclose(p.tangents, np.tile([1.0, 0.0, 0.0, 1.0], (4, 1)), atol=1e-6)


def test_strip_and_fan_become_lists(tmp_path: Path) -> None:
    # Five vertices zig-zagging along +X in the XY plane: a strip facing +Z.
    strip_pos = np.array([[0, 1, 0], [0, 0, 0], [1, 1, 0], [1, 0, 0], [2, 1, 0]], np.float32)
    fan_pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [-1, 1, 0]], np.float32)
    b = GltfBuilder()
    strip = b.mesh({"POSITION": b.accessor(strip_pos)}, mode=5)
    fan = b.mesh({"POSITION": b.accessor(fan_pos)}, b.accessor(np.arange(5, dtype=np.uint8)),
                 mode=6)
    b.node(mesh=strip)
    b.node(mesh=fan)
    scene = load_gltf(b.write(tmp_path / "a"))
    assert_valid_scene(scene)
    s, f = scene.meshes[0].primitives[0], scene.meshes[1].primitives[0]
    np.testing.assert_array_equal(s.indices.reshape(-1, 3), [[0, 1, 2], [1, 3, 2], [2, 3, 4]])
    np.testing.assert_array_equal(f.indices.reshape(-1, 3), [[1, 2, 0], [2, 3, 0], [3, 4, 0]])
    for prim in (s, f):  # every triangle faces +Z: the winding is consistent
        t = prim.positions[prim.indices.reshape(-1, 3)]
        assert (np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])[:, 2] > 0).all()
        np.testing.assert_allclose(prim.normals, np.tile([0, 0, 1.0], (5, 1)), atol=1e-6)


def test_points_and_lines_are_skipped(tmp_path: Path, caplog: pytest.LogCaptureFixture
                                      ) -> None:
    b = GltfBuilder()
    pos = b.accessor(QUAD_POSITIONS)
    b.add("meshes", {"name": "Mixed", "primitives": [
        {"attributes": {"POSITION": pos}, "mode": 0},
        {"attributes": {"POSITION": pos}, "mode": 1},
        {"attributes": {"POSITION": pos}, "indices": b.accessor(QUAD_INDICES)},
    ]})
    b.node(mesh=0)
    b.node(mesh=b.mesh({"POSITION": pos}, mode=3))  # only lines: the mesh is dropped
    with caplog.at_level(logging.WARNING, logger="himalaya.scene"):
        scene = load_gltf(b.write(tmp_path / "a"))
    assert len(scene.meshes) == 1 and len(scene.meshes[0].primitives) == 1
    assert len(scene.instances) == 1
    text = caplog.text
    assert "mesh 0 'Mixed' primitive 0: mode POINTS" in text
    assert "mesh 0 'Mixed' primitive 1: mode LINES" in text
    assert "mesh 1 primitive 0: mode LINE_STRIP" in text


def test_gpu_instancing(tmp_path: Path) -> None:
    b = GltfBuilder()
    mesh = b.quad_mesh()
    t = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0]], np.float32)
    half = np.sqrt(0.5)
    # normalized int16 quaternions, as KHR_mesh_quantization allows
    r = np.round(np.array([[0, 0, 0, 1], [0, 0, half, half], [0, 0, 0, 1]]) * 32767)
    s = np.array([[1, 1, 1], [1, 1, 1], [2, 2, 2]], np.float32)
    ext = {"attributes": {"TRANSLATION": b.accessor(t),
                          "ROTATION": b.accessor(r.astype(np.int16), normalized=True),
                          "SCALE": b.accessor(s)}}
    b.node(mesh=mesh, translation=[0, 0, 5], name="forest",
           extensions={"EXT_mesh_gpu_instancing": ext})
    b.doc["extensionsUsed"] = ["EXT_mesh_gpu_instancing"]
    scene = load_gltf(b.write(tmp_path / "a"))
    assert [i.name for i in scene.instances] == ["forest[0]", "forest[1]", "forest[2]"]
    assert all(i.mesh == 0 for i in scene.instances)
    corner = np.array([1.0, 0.0, 0.0, 1.0])  # quad vertex 1
    world = [(i.transform @ corner)[:3] for i in scene.instances]
    np.testing.assert_allclose(world, [[1, 0, 5], [10, 1, 5], [2, 10, 5]], atol=1e-4)


def test_optional_unsupported_extension_warns_once(tmp_path: Path,
                                                   caplog: pytest.LogCaptureFixture) -> None:
    b = GltfBuilder()
    b.node(mesh=b.quad_mesh())
    b.doc["extensionsUsed"] = ["KHR_materials_clearcoat", "KHR_texture_transform"]
    with caplog.at_level(logging.WARNING, logger="himalaya.scene"):
        load_gltf(b.write(tmp_path / "a"))
    records = [r for r in caplog.records if r.name == "himalaya.scene"]
    assert len(records) == 1
    assert "KHR_materials_clearcoat" in records[0].getMessage()


def test_materials(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.add("images", {"bufferView": b.view(png_bytes()), "mimeType": "image/png"})
    b.add("textures", {"source": 0})
    b.add("materials", {
        "name": "glow",
        "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1, 0.5], "metallicFactor": 0.1,
                                 "roughnessFactor": 0.7,
                                 "baseColorTexture": {"index": 0, "texCoord": 0, "extensions": {
                                     "KHR_texture_transform": {"offset": [0.5, 0],
                                                               "texCoord": 1}}}},
        "emissiveFactor": [1, 0.5, 0],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}},
        "alphaMode": "MASK", "alphaCutoff": 0.3, "doubleSided": True,
    })
    b.node(mesh=b.quad_mesh(material=0))
    scene = load_gltf(b.write(tmp_path / "a"))
    m = scene.materials[0]
    assert m.name == "glow" and m.base_color == (0.5, 0.25, 1.0, 0.5)
    assert (m.metallic, m.roughness) == (0.1, 0.7)
    assert m.emissive == (4.0, 2.0, 0.0)
    assert (m.alpha_mode, m.alpha_cutoff, m.double_sided) == ("MASK", 0.3, True)
    ref = m.textures["base_color"]
    assert ref.texcoord == 1 and ref.transform.offset == (0.5, 0.0)
    assert {"alpha_mask", "double_sided", "emissive"} <= scene.features()


def test_mirrored_node_flips_winding(tmp_path: Path) -> None:
    b = GltfBuilder()
    mesh = b.quad_mesh()
    b.node(mesh=mesh, scale=[-1, 1, 1], name="mirror")
    b.node(mesh=mesh, scale=[-1, -1, 1], name="rotated")  # two flips: a rotation
    scene = load_gltf(b.write(tmp_path / "a"))
    flips = {i.name: i.flip_winding for i in scene.instances}
    assert flips == {"mirror": True, "rotated": False}


def test_hierarchy_cameras_and_lights(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.add("cameras", {"type": "perspective", "name": "persp",
                      "perspective": {"yfov": 0.9, "znear": 0.1, "aspectRatio": 1.5}})
    b.add("cameras", {"type": "orthographic",
                      "orthographic": {"xmag": 2, "ymag": 1, "znear": 0, "zfar": 50}})
    b.doc["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"type": "directional", "intensity": 3, "color": [1, 0.5, 0.25]},
        {"type": "point", "intensity": 100, "range": 12},
        {"type": "spot", "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
    ]}}
    b.doc["extensionsUsed"] = ["KHR_lights_punctual"]
    quarter = [0, np.sin(np.pi / 4), 0, np.cos(np.pi / 4)]  # 90 degrees about +Y
    child_cam = b.node(root=False, camera=0, translation=[0, 0, 2])
    child_light = b.node(root=False, rotation=quarter,
                         extensions={"KHR_lights_punctual": {"light": 0}})
    b.node(translation=[1, 2, 3], rotation=quarter, children=[child_cam, child_light])
    b.node(camera=1, extensions={"KHR_lights_punctual": {"light": 1}})
    b.node(extensions={"KHR_lights_punctual": {"light": 2}}, translation=[0, 5, 0])
    scene = load_gltf(b.write(tmp_path / "a"))
    persp, ortho = scene.cameras
    assert (persp.type, persp.yfov, persp.znear, persp.aspect, persp.zfar) == (
        "perspective", 0.9, 0.1, 1.5, None)
    # parent turns +Z into +X: the camera sits at (1, 2, 3) + (2, 0, 0)
    np.testing.assert_allclose(persp.transform[:3, 3], [3, 2, 3], atol=1e-12)
    assert (ortho.type, ortho.xmag, ortho.ymag, ortho.zfar) == ("orthographic", 2, 1, 50)
    sun, point, spot = scene.lights
    assert sun.type == "directional" and sun.color == (1, 0.5, 0.25) and sun.intensity == 3
    # two quarter turns about +Y: the light's -Z points along +Z
    np.testing.assert_allclose(sun.direction, [0, 0, 1], atol=1e-12)
    assert point.range == 12 and point.intensity == 100
    assert (spot.inner_cone, spot.outer_cone) == (0.2, 0.5)
    np.testing.assert_allclose(spot.position, [0, 5, 0])
    assert {"directional_light", "punctual_lights"} <= scene.features()


def test_scene_selection(tmp_path: Path) -> None:
    b = GltfBuilder()
    mesh = b.quad_mesh()
    b.node(mesh=mesh, name="in scene 0")
    b.node(root=False, mesh=mesh, name="in scene 1")
    b.doc["scenes"].append({"nodes": [1], "name": "second"})
    b.doc["scene"] = 1
    scene = load_gltf(b.write(tmp_path / "a"))
    assert [i.name for i in scene.instances] == ["in scene 1"] and scene.name == "second"
    del b.doc["scene"]
    assert [i.name for i in load_gltf(b.write(tmp_path / "b")).instances] == ["in scene 0"]
    del b.doc["scenes"]
    names = sorted(i.name for i in load_gltf(b.write(tmp_path / "c")).instances)
    assert names == ["in scene 0", "in scene 1"]  # no scenes: every root node
