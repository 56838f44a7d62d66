"""Small glTF files written by tests: JSON plus a binary buffer built from numpy arrays."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path
from typing import Any, Literal

import numpy as np

COMPONENT = {np.dtype(np.int8): 5120, np.dtype(np.uint8): 5121, np.dtype(np.int16): 5122,
             np.dtype(np.uint16): 5123, np.dtype(np.uint32): 5125,
             np.dtype(np.float32): 5126}
TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}

# A unit quad in the XY plane facing +Z, u along +X and v down (-Y), CCW from +Z.
QUAD_POSITIONS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
QUAD_UVS = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
QUAD_INDICES = np.array([0, 1, 2, 0, 2, 3], np.uint16)


class GltfBuilder:
    def __init__(self) -> None:
        self.doc: dict[str, Any] = {
            "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": []}],
            "nodes": [], "meshes": [], "accessors": [], "bufferViews": [], "buffers": [],
        }
        self.bin = bytearray()

    def view(self, data: bytes, stride: int | None = None) -> int:
        self.bin.extend(b"\0" * (-len(self.bin) % 4))
        bv: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if stride is not None:
            bv["byteStride"] = stride
        self.bin.extend(data)
        self.doc["bufferViews"].append(bv)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, array: np.ndarray, normalized: bool = False, **extra: Any) -> int:
        a = np.ascontiguousarray(array)
        width = 1 if a.ndim == 1 else a.shape[1]
        acc = {"bufferView": self.view(a.tobytes()), "componentType": COMPONENT[a.dtype],
               "count": len(a), "type": TYPES[width], **extra}
        if normalized:
            acc["normalized"] = True
        return self.add("accessors", acc)

    def add(self, kind: str, item: dict[str, Any]) -> int:
        self.doc.setdefault(kind, []).append(item)
        return len(self.doc[kind]) - 1

    def mesh(self, attributes: dict[str, int], indices: int | None = None,
             mode: int | None = None, material: int | None = None, name: str = "") -> int:
        prim: dict[str, Any] = {"attributes": attributes}
        for key, value in (("indices", indices), ("mode", mode), ("material", material)):
            if value is not None:
                prim[key] = value
        return self.add("meshes", {"primitives": [prim], **({"name": name} if name else {})})

    def quad_mesh(self, material: int | None = None, uvs: bool = True, name: str = "") -> int:
        attrs = {"POSITION": self.accessor(QUAD_POSITIONS)}
        if uvs:
            attrs["TEXCOORD_0"] = self.accessor(QUAD_UVS)
        return self.mesh(attrs, self.accessor(QUAD_INDICES), material=material, name=name)

    def node(self, root: bool = True, **fields: Any) -> int:
        index = self.add("nodes", fields)
        if root:
            self.doc["scenes"][0]["nodes"].append(index)
        return index

    def write(self, path: Path, layout: Literal["file", "datauri", "glb"] = "file") -> Path:
        doc = json.loads(json.dumps(self.doc))
        data = bytes(self.bin)
        if data:
            doc["buffers"] = [{"byteLength": len(data)}]
        if layout == "glb":
            return _write_glb(path.with_suffix(".glb"), doc, data)
        if data and layout == "file":
            bin_path = path.with_suffix(".bin")
            bin_path.write_bytes(data)
            doc["buffers"][0]["uri"] = bin_path.name
        elif data:
            encoded = base64.b64encode(data).decode()
            doc["buffers"][0]["uri"] = f"data:application/octet-stream;base64,{encoded}"
        path = path.with_suffix(".gltf")
        path.write_text(json.dumps(doc))
        return path


def _write_glb(path: Path, doc: dict[str, Any], data: bytes) -> Path:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    data += b"\0" * (-len(data) % 4)
    chunks = struct.pack("<I4s", len(text), b"JSON") + text
    if data:
        chunks += struct.pack("<I4s", len(data), b"BIN\0") + data
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)
    return path
