"""Accessors decoded to numpy arrays: strides, matrix column padding, sparse substitution
and normalized integers (which also covers KHR_mesh_quantization)."""

from __future__ import annotations

import numpy as np
import pygltflib

from himalaya.scene.gltf.buffers import BufferStore, View
from himalaya.scene.gltf.errors import SceneError, element, label, lookup

COMPONENT_DTYPES: dict[int, np.dtype] = {
    5120: np.dtype("<i1"), 5121: np.dtype("<u1"), 5122: np.dtype("<i2"),
    5123: np.dtype("<u2"), 5125: np.dtype("<u4"), 5126: np.dtype("<f4"),
}
# (columns, rows): vectors are one column.
TYPE_SHAPES: dict[str, tuple[int, int]] = {
    "SCALAR": (1, 1), "VEC2": (1, 2), "VEC3": (1, 3), "VEC4": (1, 4),
    "MAT2": (2, 2), "MAT3": (3, 3), "MAT4": (4, 4),
}
_INDEX_TYPES = (5121, 5123, 5125)


class AccessorReader:
    """Reads accessors once each; the arrays it returns are shared and read-only."""

    def __init__(self, gltf: pygltflib.GLTF2, buffers: BufferStore) -> None:
        self._gltf = gltf
        self._buffers = buffers
        self._raw: dict[int, np.ndarray] = {}
        self._float: dict[int, np.ndarray] = {}

    def accessor(self, index: object, owner: str, field: str) -> pygltflib.Accessor:
        return lookup(self._gltf.accessors, index, "accessor", owner, field)

    def raw(self, index: int, owner: str, field: str) -> np.ndarray:
        """(count, components) in the accessor's own component type."""
        acc = self.accessor(index, owner, field)
        if index not in self._raw:
            with element(label("accessor", index, acc.name)):
                arr = self._decode(index, acc)
            arr.setflags(write=False)
            self._raw[index] = arr
        return self._raw[index]

    def floats(self, index: int, owner: str, field: str) -> np.ndarray:
        """(count, components) float32; normalized integers mapped to [0, 1] or [-1, 1]."""
        if index not in self._float:
            raw = self.raw(index, owner, field)
            acc = self._gltf.accessors[index]
            out = _normalize(raw) if acc.normalized else raw.astype(np.float32)
            out.setflags(write=False)
            self._float[index] = out
        return self._float[index]

    def _decode(self, index: int, acc: pygltflib.Accessor) -> np.ndarray:
        what = _describe(index, acc)
        dtype = COMPONENT_DTYPES.get(acc.componentType)
        if dtype is None:
            raise SceneError(f"{what}: unknown componentType {acc.componentType}")
        shape = TYPE_SHAPES.get(acc.type)
        if shape is None:
            raise SceneError(f"{what}: unknown type {acc.type!r}")
        if acc.count is not None and (not isinstance(acc.count, int)
                                      or isinstance(acc.count, bool)):
            raise SceneError(f"{what}: count must be an integer (is {acc.count!r})")
        count = int(acc.count) if acc.count is not None else -1
        if count < 1:
            raise SceneError(f"{what}: count must be at least 1 (is {acc.count})")
        if acc.bufferView is None:
            data = np.zeros((count, shape[0] * shape[1]), dtype)  # all zeros unless sparse
        else:
            view = self._buffers.view(acc.bufferView, what)
            data = _strided(view, int(acc.byteOffset or 0), count, dtype, shape, what)
        if acc.sparse is not None:
            data = self._apply_sparse(what, acc, data, dtype, shape)
        return data

    def _apply_sparse(self, what: str, acc: pygltflib.Accessor, data: np.ndarray,
                      dtype: np.dtype, shape: tuple[int, int]) -> np.ndarray:
        sp = acc.sparse
        n = int(sp.count)
        if n < 1:
            raise SceneError(f"{what}: sparse.count must be at least 1 (is {n})")
        itype = sp.indices.componentType
        if itype not in _INDEX_TYPES:
            raise SceneError(f"{what}: sparse indices have componentType {itype}; "
                             "expected 5121, 5123 or 5125")
        iview = self._buffers.view(sp.indices.bufferView, what, "sparse.indices.bufferView")
        idx = _strided(iview, int(sp.indices.byteOffset or 0), n, COMPONENT_DTYPES[itype],
                       (1, 1), f"{what} sparse indices", packed=True)[:, 0].astype(np.int64)
        vview = self._buffers.view(sp.values.bufferView, what, "sparse.values.bufferView")
        values = _strided(vview, int(sp.values.byteOffset or 0), n, dtype, shape,
                          f"{what} sparse values", packed=True)
        bad = idx >= len(data)
        if bad.any():
            raise SceneError(f"{what}: sparse index {int(idx[bad][0])} out of range "
                             f"({len(data)} elements)")
        out = data.copy()
        out[idx] = values
        return out


def _describe(index: int, acc: pygltflib.Accessor) -> str:
    base = label("accessor", index, acc.name)
    return f"{base} (bufferView {acc.bufferView})" if acc.bufferView is not None else base


def _strided(view: View, byte_offset: int, count: int, dtype: np.dtype,
             shape: tuple[int, int], what: str, packed: bool = False) -> np.ndarray:
    """Elements of ``view`` as a (count, cols*rows) array, honouring byteStride and the
    4-byte column alignment glTF requires for small-component matrices."""
    cols, rows = shape
    column = rows * dtype.itemsize
    col_stride = column if cols == 1 else (column + 3) // 4 * 4
    elem = cols * col_stride if cols > 1 else column
    stride = elem if packed or view.stride is None else view.stride
    if stride < elem:
        raise SceneError(f"{what}: byteStride {stride} is smaller than an element "
                         f"({elem} bytes)")
    start = view.offset + byte_offset
    end = start + stride * (count - 1) + elem
    if byte_offset < 0:
        raise SceneError(f"{what}: negative byteOffset")
    if end > view.size:
        raise SceneError(f"{what}: reads bytes {start}..{end} past the end of buffer "
                         f"{view.buffer_index} ({view.size} bytes)")
    if end > view.offset + view.length:
        raise SceneError(f"{what}: reads bytes {start}..{end} past the end of bufferView "
                         f"{view.index} (bytes {view.offset}..{view.offset + view.length})")
    arr = np.ndarray((count, cols, rows), dtype=dtype, buffer=view.data, offset=start,
                     strides=(stride, col_stride, dtype.itemsize))
    return arr.reshape(count, cols * rows).copy()


_NORM_MAX = {np.dtype("<i1"): 127.0, np.dtype("<u1"): 255.0, np.dtype("<i2"): 32767.0,
             np.dtype("<u2"): 65535.0, np.dtype("<u4"): 4294967295.0}


def _normalize(raw: np.ndarray) -> np.ndarray:
    scale = _NORM_MAX.get(raw.dtype)
    if scale is None:  # float data flagged as normalized: nothing to map
        return raw.astype(np.float32)
    out = raw.astype(np.float32) / np.float32(scale)
    if raw.dtype.kind == "i":
        np.maximum(out, -1.0, out=out)  # -128 and -32768 map to -1 as the spec says
    return out
