"""Buffers and buffer views: the raw bytes accessors and embedded images read from."""

from __future__ import annotations

from dataclasses import dataclass

from himalaya.scene.gltf.document import Document
from himalaya.scene.gltf.errors import SceneError, element, label, lookup
from himalaya.scene.gltf.uris import read_uri, uri_name


@dataclass(frozen=True)
class View:
    """A buffer view resolved to its buffer's bytes."""

    index: int
    buffer_index: int
    data: bytes  # the whole buffer
    size: int  # the buffer's byteLength
    offset: int
    length: int
    stride: int | None


class BufferStore:
    """Loads each buffer on first use, checks it against its byteLength, and resolves views."""

    def __init__(self, doc: Document) -> None:
        self._doc = doc
        self._buffers: dict[int, bytes] = {}

    def buffer(self, index: int, owner: str) -> tuple[bytes, int]:
        """The buffer's bytes and its declared byteLength."""
        buf = lookup(self._doc.gltf.buffers, index, "buffer", owner, "buffer")
        what = label("buffer", index, uri_name(buf.uri) if buf.uri else None)
        with element(what):
            if index not in self._buffers:
                self._buffers[index] = self._load(index, what)
            declared = int(buf.byteLength) if buf.byteLength is not None else None
        data = self._buffers[index]
        if declared is None:
            raise SceneError(f"{what}: has no byteLength")
        if len(data) < declared:
            raise SceneError(f"{what}: byteLength is {declared} but the data holds "
                             f"{len(data)} bytes")
        return data, declared

    def view(self, index: int, owner: str, field: str = "bufferView") -> View:
        bv = lookup(self._doc.gltf.bufferViews, index, "bufferView", owner, field)
        what = label("bufferView", index, bv.name)
        with element(what):
            data, size = self.buffer(bv.buffer, what)
            offset = int(bv.byteOffset or 0)
            length = int(bv.byteLength)
            stride = int(bv.byteStride) if bv.byteStride else None
        if offset < 0 or length < 0:
            raise SceneError(f"{what}: negative byteOffset or byteLength")
        if stride is not None and not 4 <= stride <= 252:
            raise SceneError(f"{what}: byteStride {stride} is outside 4..252")
        return View(index, int(bv.buffer), data, size, offset, length, stride)

    def view_bytes(self, index: int, owner: str) -> bytes:
        """The bytes of a whole view (embedded images), checked against its buffer."""
        v = self.view(index, owner)
        end = v.offset + v.length
        if end > v.size:
            raise SceneError(f"{label('bufferView', index)}: bytes {v.offset}..{end} lie past "
                             f"the end of buffer {v.buffer_index} ({v.size} bytes)")
        return v.data[v.offset:end]

    def _load(self, index: int, what: str) -> bytes:
        buf = self._doc.gltf.buffers[index]
        if buf.uri is not None:
            length = buf.byteLength
            if not isinstance(length, int) or isinstance(length, bool) or length < 0:
                raise SceneError(f"{what}: byteLength must be a non-negative integer, "
                                 f"not {length!r}")
            try:
                return read_uri(buf.uri, self._doc.base_dir, byte_length=length)
            except SceneError as exc:
                raise SceneError(f"{what}: {exc}") from None
        if index == 0 and self._doc.glb_blob is not None:
            return self._doc.glb_blob
        if index == 0 and self._doc.path.suffix.lower() == ".glb":
            raise SceneError(f"{what}: has no uri and the GLB has no binary chunk")
        raise SceneError(f"{what}: has no uri (only the first buffer of a GLB may omit it)")
