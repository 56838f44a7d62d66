"""glTF and .hdr inputs that break the spec or would make us do unbounded work are
refused with one message naming the file and the element."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import pytest

from himalaya.scene.environment import load_hdr

from .test_gltf_errors import expect_error, quad_scene


def _edit(path: Path, change) -> Path:
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))
    return path


def test_camera_on_a_zero_scale_node(tmp_path):
    b = quad_scene()
    b.add("cameras", {"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}})
    b.node(camera=0, scale=[0, 0, 0])
    expect_error(b.write(tmp_path / "s"), "camera 0: its node's transform scales an axis to zero")


def test_spec_minimums(tmp_path):
    b = quad_scene()
    b.doc.setdefault("extensionsUsed", []).append("KHR_lights_punctual")
    b.doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point",
                                                                "intensity": -5}]}}
    b.node(extensions={"KHR_lights_punctual": {"light": 0}})
    expect_error(b.write(tmp_path / "light"), "light 0: intensity and color must not be negative")
    b = quad_scene()
    b.add("materials", {"emissiveFactor": [1, 1, 1], "extensions": {
        "KHR_materials_emissive_strength": {"emissiveStrength": -2.0}}})
    b.doc["meshes"][0]["primitives"][0]["material"] = 0
    expect_error(b.write(tmp_path / "emissive"), "emissiveStrength must not be negative")
    b = quad_scene()
    b.add("meshes", {"primitives": []})
    b.node(mesh=1)
    expect_error(b.write(tmp_path / "empty"), "mesh 1: has no primitives")


def test_integers_are_integers(tmp_path):
    path = _edit(quad_scene().write(tmp_path / "s"),
                 lambda d: d["accessors"][0].__setitem__("count", "4"))
    expect_error(path, "accessors[0]: count must be an integer (is '4')")
    glb = quad_scene().write(tmp_path / "g", layout="glb")
    data = bytearray(glb.read_bytes())
    struct.pack_into("<I", data, 4, 1)
    glb.write_bytes(data)
    expect_error(glb, "GLB version 1; only version 2")


def _hdr(path: Path, w: int, h: int, body: bytes | None = None) -> Path:
    head = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (h, w)
    path.write_bytes(head + (body if body is not None else bytes(4 * w * h)))
    return path


@pytest.mark.parametrize("w, h, phrase", [
    (1, 1, "1x1 is too small"), (2, 1, "2x1 is too small"),
    (100000, 100000, "claims 100000x100000 pixels"),
])
def test_hdr_sizes(tmp_path, w, h, phrase):
    body = b"\0" * 16 if w * h > 1000 else None
    with pytest.raises(ValueError, match=phrase):
        load_hdr(_hdr(tmp_path / "e.hdr", w, h, body))


def test_hdr_paths(tmp_path):
    with pytest.raises(ValueError, match="is a folder"):
        load_hdr(tmp_path)
    with pytest.raises(ValueError, match="empty path"):
        load_hdr("")
    (tmp_path / "bad.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\nnonsense\n")
    with pytest.raises(ValueError, match="no resolution line"):
        load_hdr(tmp_path / "bad.hdr")
