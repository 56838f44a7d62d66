"""Broken files raise SceneError naming the file and the element, never a bare KeyError."""

from __future__ import annotations

import base64
import contextlib
import copy
import io
import json
import logging
import random
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from himalaya.scene.gltf import SceneError, load_gltf

from .gltf_builder import QUAD_POSITIONS, GltfBuilder


def expect_error(path: Path, *fragments: str) -> str:
    with pytest.raises(SceneError) as info:
        load_gltf(path)
    message = str(info.value)
    assert isinstance(info.value, ValueError)
    assert message.startswith(f"{path}: "), message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


def quad_scene(name: str = "") -> GltfBuilder:
    b = GltfBuilder()
    b.node(mesh=b.quad_mesh(name=name))
    return b


def test_accessor_past_end_of_buffer(tmp_path: Path) -> None:
    b = quad_scene()
    b.doc["bufferViews"][0]["byteLength"] = 480  # the view claims more than the buffer has
    b.doc["accessors"][0]["count"] = 40
    path = b.write(tmp_path / "Foo")
    size = len(b.bin)
    expect_error(path, f"accessor 0 (bufferView 0): reads bytes 0..480 past the end of "
                       f"buffer 0 ({size} bytes)")


def test_accessor_past_end_of_buffer_view(tmp_path: Path) -> None:
    b = quad_scene()
    b.doc["accessors"][0]["count"] = 5  # 60 bytes from a 48-byte view
    expect_error(b.write(tmp_path / "a"), "accessor 0 (bufferView 0): reads bytes 0..60",
                 "past the end of bufferView 0")


def test_index_out_of_range(tmp_path: Path) -> None:
    b = GltfBuilder()
    mesh = b.mesh({"POSITION": b.accessor(QUAD_POSITIONS)},
                  b.accessor(np.array([0, 1, 812], np.uint16)), name="Cube")
    b.node(mesh=mesh)
    expect_error(b.write(tmp_path / "a"),
                 "mesh 0 'Cube' primitive 0: index 812 out of range (4 vertices)")


def test_missing_image_file(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.add("images", {"uri": "wood.png"})
    b.add("textures", {"source": 0})
    b.add("materials", {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}})
    b.node(mesh=b.quad_mesh(material=0))
    expect_error(b.write(tmp_path / "a"),
                 f"texture 0 (image 0 'wood.png'): file not found: {tmp_path / 'wood.png'}")


def test_undecodable_image(tmp_path: Path) -> None:
    b = GltfBuilder()
    (tmp_path / "junk.png").write_bytes(b"not a png at all")
    b.add("images", {"uri": "junk.png"})
    b.add("textures", {"source": 0})
    b.add("materials", {"emissiveTexture": {"index": 0}})
    b.node(mesh=b.quad_mesh(material=0))
    expect_error(b.write(tmp_path / "a"), "texture 0 (image 0 'junk.png'): cannot decode")


def test_material_refers_to_missing_texture(tmp_path: Path) -> None:
    b = GltfBuilder()
    for _ in range(5):
        b.add("materials", {})
    b.doc["materials"][4] = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 9}}}
    b.node(mesh=b.quad_mesh(material=4))
    expect_error(b.write(tmp_path / "a"),
                 "material 4: baseColorTexture refers to texture 9, which does not exist")


def test_primitive_refers_to_missing_material(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.node(mesh=b.quad_mesh(material=3))
    expect_error(b.write(tmp_path / "a"), "mesh 0 primitive 0: material refers to material 3")


def test_attribute_refers_to_missing_accessor(tmp_path: Path) -> None:
    b = quad_scene()
    b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 42
    expect_error(b.write(tmp_path / "a"),
                 "mesh 0 primitive 0: attribute NORMAL refers to accessor 42")


def test_bad_json(tmp_path: Path) -> None:
    path = tmp_path / "bad.gltf"
    path.write_text('{"asset": {"version": "2.0"},\n "nodes": [}\n')
    expect_error(path, "not valid JSON", "line 2")


def test_not_a_gltf(tmp_path: Path) -> None:
    path = tmp_path / "other.gltf"
    path.write_text(json.dumps({"hello": "world"}))
    expect_error(path, "not a glTF file")
    binary = tmp_path / "noise.glb"
    binary.write_bytes(bytes(range(256)))
    expect_error(binary, "not a glTF file")


def test_truncated_glb(tmp_path: Path) -> None:
    path = quad_scene().write(tmp_path / "a", layout="glb")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    expect_error(path, "truncated GLB")


def test_missing_bin(tmp_path: Path) -> None:
    path = quad_scene().write(tmp_path / "Foo")
    (tmp_path / "Foo.bin").unlink()
    expect_error(path, "buffer 0 'Foo.bin': file not found", str(tmp_path / "Foo.bin"))


def test_short_bin(tmp_path: Path) -> None:
    path = quad_scene().write(tmp_path / "Foo")
    (tmp_path / "Foo.bin").write_bytes(b"\0" * 8)
    expect_error(path, "buffer 0 'Foo.bin': byteLength is", "holds 8 bytes")


def test_missing_file(tmp_path: Path) -> None:
    expect_error(tmp_path / "nothing.gltf", "file not found")


def test_unknown_component_type(tmp_path: Path) -> None:
    b = quad_scene()
    b.doc["accessors"][0]["componentType"] = 1234
    expect_error(b.write(tmp_path / "a"), "accessor 0 (bufferView 0): unknown componentType 1234")


def test_sparse_index_out_of_range(tmp_path: Path) -> None:
    b = quad_scene()
    b.doc["accessors"][0]["sparse"] = {
        "count": 1,
        "indices": {"bufferView": b.view(np.array([7], np.uint32).tobytes()),
                    "componentType": 5125},
        "values": {"bufferView": b.view(np.zeros(3, np.float32).tobytes())},
    }
    expect_error(b.write(tmp_path / "a"), "accessor 0", "sparse index 7 out of range (4 elements)")


def test_node_cycle(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.node(children=[1], name="a")
    b.node(root=False, children=[0], name="b")
    expect_error(b.write(tmp_path / "a"), "node 0 'a': reached twice")


def test_node_child_missing(tmp_path: Path) -> None:
    b = GltfBuilder()
    b.node(children=[5])
    expect_error(b.write(tmp_path / "a"), "node 0: children refers to node 5, which does not exist")


def test_malformed_values_name_the_element(tmp_path: Path) -> None:
    b = quad_scene()
    b.doc["nodes"][0]["translation"] = [1, 2]
    expect_error(b.write(tmp_path / "a"), "node 0: translation must be 3 finite numbers")
    b = quad_scene()
    b.add("materials", {"alphaMode": "SOMETIMES"})
    expect_error(b.write(tmp_path / "b"), "material 0: unknown alphaMode 'SOMETIMES'")
    b = quad_scene()
    b.add("materials", {"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1]}})
    expect_error(b.write(tmp_path / "c"), "material 0: baseColorFactor must be a list of 4")
    # pygltflib's own decoding catches wrongly typed values before the loader sees them
    b = quad_scene()
    b.add("materials", {"pbrMetallicRoughness": {"baseColorFactor": [1, 1, "x", 1]}})
    expect_error(b.write(tmp_path / "d"), "not a readable glTF file")


def test_required_unsupported_extension(tmp_path: Path) -> None:
    b = quad_scene()
    b.doc["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    b.doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    message = expect_error(b.write(tmp_path / "a"), "KHR_draco_mesh_compression")
    assert re.search(r"requires extension KHR_draco_mesh_compression, which .* not support",
                     message)


def test_nan_positions(tmp_path: Path) -> None:
    b = GltfBuilder()
    pos = QUAD_POSITIONS.copy()
    pos[2, 1] = np.nan
    b.node(mesh=b.mesh({"POSITION": b.accessor(pos)}))
    expect_error(b.write(tmp_path / "a"), "mesh 0 primitive 0: POSITION", "NaN")


def _json_paths(obj: object, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _json_paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _json_paths(v, (*prefix, i))
    return out


def test_random_corruption_only_raises_scene_error(tmp_path: Path) -> None:
    """Mutated JSON values either load or raise SceneError: nothing else escapes."""
    png = io.BytesIO()
    Image.new("RGB", (2, 2)).save(png, "PNG")
    b = GltfBuilder()
    b.add("images", {"uri": "data:image/png;base64," + base64.b64encode(png.getvalue()).decode()})
    b.add("samplers", {"wrapS": 33071})
    b.add("textures", {"source": 0, "sampler": 0})
    b.add("materials", {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                        "normalTexture": {"index": 0}})
    b.add("cameras", {"type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.1}})
    child = b.node(root=False, camera=0, translation=[0, 0, 1])
    b.node(mesh=b.quad_mesh(material=0), children=[child], scale=[1, 2, 1])
    base = b.doc
    paths = _json_paths(base)
    rng = random.Random(7)
    junk = [None, -1, 0, 2, 99, 1e30, -0.5, "x", [], {}, [1, 2], True, 5126, "VEC3", 5]
    logging.getLogger("himalaya.scene").disabled = True
    try:
        for trial in range(150):
            b.doc = copy.deepcopy(base)
            for _ in range(rng.randint(1, 3)):
                *parents, key = rng.choice(paths)
                node = b.doc
                try:
                    for k in parents:
                        node = node[k]
                    node[key] = rng.choice(junk)
                except (KeyError, IndexError, TypeError):
                    pass
            path = b.write(tmp_path / f"t{trial}", layout="datauri")
            with contextlib.suppress(SceneError):
                load_gltf(path)
    finally:
        logging.getLogger("himalaya.scene").disabled = False
