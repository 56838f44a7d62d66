"""Reading a .gltf or .glb file into pygltflib's object model, with readable errors."""

from __future__ import annotations

import dataclasses
import json
import logging
import stat
import struct
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pygltflib

from himalaya.scene.gltf.errors import SceneError

log = logging.getLogger("himalaya.scene")

_GLB_MAGIC = b"glTF"


@dataclass
class Document:
    path: Path
    gltf: pygltflib.GLTF2
    glb_blob: bytes | None  # the GLB BIN chunk, when the file is a GLB that has one

    @property
    def base_dir(self) -> Path:
        """Relative URIs resolve against the folder of the file."""
        return self.path.parent


def read_document(path: Path) -> Document:
    try:
        # a device or a FIFO (/dev/zero, a pipe) would be read for ever, or block
        if not stat.S_ISREG(path.stat().st_mode):
            raise SceneError("not a regular file")
        data = path.read_bytes()
    except FileNotFoundError:
        raise SceneError("file not found") from None
    except OSError as exc:
        raise SceneError(f"cannot read the file: {exc.strerror}") from None
    # Decide by content rather than by extension: a misnamed file still loads.
    gltf = _parse_glb(data) if data[:4] == _GLB_MAGIC else _parse_json(data)
    _check_version(gltf)
    _check_arrays(gltf)
    blob = gltf.binary_blob() if data[:4] == _GLB_MAGIC else None
    return Document(path=path, gltf=gltf, glb_blob=blob)


def _parse_json(data: bytes) -> pygltflib.GLTF2:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SceneError("not a glTF file (neither GLB nor UTF-8 JSON)") from None
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(
            f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise SceneError(f"not valid JSON: {exc}") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("asset"), dict):
        raise SceneError("not a glTF file: the JSON has no 'asset' object")
    _check_integers(raw)
    gltf = _quietly(lambda: pygltflib.GLTF2.from_json(text, infer_missing=True))
    assert gltf is not None  # from_json returns an object or raises
    return gltf


def _parse_glb(data: bytes) -> pygltflib.GLTF2:
    if len(data) < 12:
        raise SceneError(f"truncated GLB: {len(data)} bytes, shorter than its header")
    version, declared = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise SceneError(f"GLB version {version}; only version 2 (glTF 2.0) is supported")
    if declared > len(data):
        raise SceneError(f"truncated GLB: the header says {declared} bytes, the file has "
                         f"{len(data)}")
    if len(data) >= 20:
        length, kind = struct.unpack_from("<II", data, 12)
        if kind == 0x4E4F534A:  # the JSON chunk comes first
            try:
                raw = json.loads(data[20:20 + length].decode("utf-8"))
            except ValueError as exc:  # undecodable, unparsable, or a 5000-digit integer
                raise SceneError(f"the GLB's JSON chunk is not valid JSON: {exc}") from None
            if isinstance(raw, dict):
                _check_integers(raw)
    gltf = _quietly(lambda: pygltflib.GLTF2.load_from_bytes(data))
    if gltf is None:
        raise SceneError("GLB without a JSON chunk")
    return gltf


# integer fields pygltflib would coerce from strings or floats without a word
_INTEGER_FIELDS = {
    "accessors": ("count", "componentType", "byteOffset", "bufferView"),
    "bufferViews": ("buffer", "byteLength", "byteOffset", "byteStride"),
    "buffers": ("byteLength",),
}


def _check_integers(raw: dict) -> None:
    """The fields pygltflib coerces without a word: integers from strings or floats, and
    extension lists from a string (into a list of its letters)."""
    for name in ("extensionsUsed", "extensionsRequired"):
        v = raw.get(name)
        if v is not None and (not isinstance(v, list) or
                              not all(isinstance(e, str) for e in v)):
            raise SceneError(f"{name} must be a list of extension names (is {v!r})")
    for array, names in _INTEGER_FIELDS.items():
        items = raw.get(array)
        if not isinstance(items, list):
            continue
        for i, item in enumerate(items):
            if not isinstance(item, dict):
                continue
            for name in names:
                v = item.get(name)
                if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
                    raise SceneError(f"{array}[{i}]: {name} must be an integer (is {v!r})")


def _quietly(parse: Callable[[], pygltflib.GLTF2 | None]) -> pygltflib.GLTF2 | None:
    """Run a pygltflib parse; its warnings go to our logger, its failures become SceneError."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            gltf = parse()
        except SceneError:
            raise
        except Exception as exc:  # pygltflib raises whatever its JSON decoding hits
            raise SceneError(f"not a readable glTF file: {type(exc).__name__}: {exc}") from None
    for w in caught:
        log.warning("pygltflib: %s", w.message)
    return gltf


def _check_arrays(gltf: pygltflib.GLTF2) -> None:
    """Top-level arrays must hold objects: pygltflib passes other JSON values through."""
    for f in dataclasses.fields(gltf):
        items = getattr(gltf, f.name)
        if f.name in ("extensionsUsed", "extensionsRequired"):
            if not isinstance(items, list) or not all(isinstance(e, str) for e in items):
                raise SceneError(f"{f.name} must be a list of extension names")
        elif isinstance(items, list):
            for i, item in enumerate(items):
                if not dataclasses.is_dataclass(item):
                    raise SceneError(f"{f.name}[{i}] is not an object (is {item!r})")
        elif items is not None and f.name not in ("scene", "asset", "extensions", "extras"):
            raise SceneError(f"{f.name} must be a list (is {items!r})")


def _check_version(gltf: pygltflib.GLTF2) -> None:
    version = str(getattr(gltf.asset, "version", "") or "")
    if version.split(".")[0] != "2":
        raise SceneError(f"asset.version is '{version}'; only glTF 2.x is supported")
    min_version = gltf.asset.minVersion
    if min_version and min_version not in ("2.0",):
        raise SceneError(f"asset.minVersion is '{min_version}'; only glTF 2.0 is supported")
