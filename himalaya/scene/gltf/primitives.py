"""Mesh primitives to triangle lists with every attribute present."""

from __future__ import annotations

import logging

import numpy as np
import pygltflib

from himalaya.scene.gltf.accessors import AccessorReader
from himalaya.scene.gltf.errors import SceneError, element
from himalaya.scene.gltf.normals import generate_normals, repair_normals
from himalaya.scene.gltf.tangents import generate_tangents, repair_tangents
from himalaya.scene.scene_data import Primitive

log = logging.getLogger("himalaya.scene")

TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = 4, 5, 6
_NOT_TRIANGLES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP"}
_INDEX_TYPES = (5121, 5123, 5125)


def triangle_list(indices: np.ndarray, mode: int) -> np.ndarray:
    """(3T,) vertex indices of the triangles a TRIANGLES, STRIP or FAN index list draws,
    in the winding glTF specifies for each mode."""
    n = len(indices)
    if mode == TRIANGLES:
        return indices[: n - n % 3]
    if n < 3:
        return indices[:0]
    i = np.arange(n - 2)
    if mode == TRIANGLE_STRIP:
        odd = i % 2  # every other strip triangle swaps its last two corners
        tris = np.stack([indices[i], indices[i + 1 + odd], indices[i + 2 - odd]], axis=1)
    elif mode == TRIANGLE_FAN:
        tris = np.stack([indices[i + 1], indices[i + 2], np.full_like(i, indices[0])], axis=1)
    else:
        raise ValueError(f"not a triangle mode: {mode}")
    return tris.reshape(-1)


def build_primitive(reader: AccessorReader, prim: pygltflib.Primitive, what: str,
                    tangent_uv_set: int) -> Primitive | None:
    """None (and a warning) for point and line primitives, which are not drawn."""
    mode = TRIANGLES if prim.mode is None else prim.mode
    if mode in _NOT_TRIANGLES:
        log.warning("%s: mode %s is not drawn (only triangles are); skipped", what,
                    _NOT_TRIANGLES[mode])
        return None
    if mode not in (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN):
        raise SceneError(f"{what}: unknown mode {mode}")
    with element(what):
        return _build(reader, prim, what, mode, tangent_uv_set)


def _build(reader: AccessorReader, prim: pygltflib.Primitive, what: str, mode: int,
           tangent_uv_set: int) -> Primitive:
    attrs = prim.attributes
    if attrs is None or getattr(attrs, "POSITION", None) is None:
        raise SceneError(f"{what}: has no POSITION attribute")
    count = len(reader.raw(attrs.POSITION, what, "attribute POSITION"))

    def attribute(name: str, widths: tuple[int, ...]) -> np.ndarray | None:
        index = getattr(attrs, name, None)
        if index is None:
            return None
        field = f"attribute {name}"
        data = reader.floats(index, what, field)
        if data.shape[1] not in widths:
            raise SceneError(f"{what}: {name} (accessor {index}) has {data.shape[1]} "
                             f"components; expected {' or '.join(map(str, widths))}")
        if name != "POSITION" and len(data) != count:
            raise SceneError(f"{what}: {name} (accessor {index}) has {len(data)} elements, "
                             f"POSITION has {count}")
        return data

    positions = attribute("POSITION", (3,))
    assert positions is not None
    if not np.isfinite(positions).all():
        raise SceneError(f"{what}: POSITION (accessor {attrs.POSITION}) holds NaN or Inf")
    indices = triangle_list(_indices(reader, prim, what, count), mode)

    uv0 = _finite(attribute("TEXCOORD_0", (2,)), (count, 2), 0.0)
    file_uv1 = attribute("TEXCOORD_1", (2,))
    uv1 = _finite(file_uv1, (count, 2), 0.0)
    colors = _colors(attribute("COLOR_0", (3, 4)), count)
    file_normals = attribute("NORMAL", (3,))
    normals = (generate_normals(positions, indices) if file_normals is None
               else repair_normals(file_normals, positions, indices))
    tangent_uvs = uv1 if tangent_uv_set == 1 else uv0
    file_tangents = attribute("TANGENT", (4,))
    tangents = (generate_tangents(positions, normals, tangent_uvs, indices)
                if file_tangents is None
                else repair_tangents(file_tangents, positions, normals, tangent_uvs, indices))
    material = -1 if prim.material is None else prim.material
    return Primitive(
        positions=np.array(positions, dtype=np.float32),  # owned: the read is cached
        normals=normals.astype(np.float32),
        tangents=tangents.astype(np.float32),
        uv0=uv0, uv1=uv1, colors=colors,
        indices=indices.astype(np.uint32),
        material=material,
        uv1_from_file=file_uv1 is not None,
    )


def _indices(reader: AccessorReader, prim: pygltflib.Primitive, what: str,
             count: int) -> np.ndarray:
    if prim.indices is None:
        return np.arange(count, dtype=np.int64)
    acc = reader.accessor(prim.indices, what, "indices")
    if acc.componentType not in _INDEX_TYPES or acc.type != "SCALAR":
        raise SceneError(f"{what}: indices (accessor {prim.indices}) are {acc.type} of "
                         f"componentType {acc.componentType}; expected unsigned SCALAR")
    idx = reader.raw(prim.indices, what, "indices").reshape(-1).astype(np.int64)
    bad = idx >= count
    if bad.any():
        raise SceneError(f"{what}: index {int(idx[bad][0])} out of range ({count} vertices)")
    return idx


def _finite(data: np.ndarray | None, shape: tuple[int, int], fill: float) -> np.ndarray:
    if data is None:
        return np.full(shape, fill, dtype=np.float32)
    return np.nan_to_num(data, nan=fill, posinf=fill, neginf=fill).astype(np.float32)


def _colors(data: np.ndarray | None, count: int) -> np.ndarray:
    rgba = np.ones((count, 4), dtype=np.float32)
    if data is not None:
        rgba[:, : data.shape[1]] = np.nan_to_num(data, nan=1.0, posinf=1.0, neginf=0.0)
    return rgba
