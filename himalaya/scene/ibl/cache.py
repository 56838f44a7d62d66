"""The disk cache of baked IBLs: one file per content hash, ``<root>/<key>.ibl``.

The file is written and verified by ``himalaya.rhi.cache_files`` (a header seal: nothing
but this module reads it). Its payload is an uncompressed ``.npz``: a ``manifest`` member
(format version and bake parameters, JSON as uint8) and ``<image>_mip<m>`` members, each
a (layers, h, w, channels) float16 array, the GPU's texels bit for bit. One file rather
than a folder of them, because a file can be replaced atomically while a folder cannot:
a second process baking the same map, or a reader in the middle of loading, sees an old
whole entry or a new whole one. An entry that fails its seal is removed and reported as
a miss, so the caller rebakes and rewrites it.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from himalaya.rhi.cache_files import cache_root, read_verified, write_atomic
from himalaya.scene.ibl.images import IMAGE_NAMES, image_descs
from himalaya.scene.ibl.params import BakeParams

log = logging.getLogger("himalaya.ibl")

FORMAT_VERSION = 2
ENTRY_SUFFIX = ".ibl"
_MANIFEST = "manifest"
_CHANNELS = {"rgba16f": 4, "rg16f": 2}


def default_cache_dir() -> Path:
    return cache_root("ibl")


def cache_key(rgba: np.ndarray, params: BakeParams, shader_sources: Sequence[bytes]) -> str:
    """SHA-256 over the sanitized map, the parameters and the bake shaders' sources."""
    h = hashlib.sha256()
    h.update(f"himalaya-ibl/{FORMAT_VERSION}".encode())
    h.update(json.dumps(params.as_dict(), sort_keys=True).encode())
    for source in shader_sources:
        h.update(hashlib.sha256(source).digest())
    h.update(repr((rgba.shape, str(rgba.dtype))).encode())
    h.update(np.ascontiguousarray(rgba).data)
    return h.hexdigest()


def expected_shapes(params: BakeParams) -> dict[str, list[tuple[int, ...]]]:
    shapes: dict[str, list[tuple[int, ...]]] = {}
    for name, desc in image_descs(params).items():
        channels = _CHANNELS[desc.format]
        shapes[name] = [
            (desc.layers, desc.mip_size(m)[1], desc.mip_size(m)[0], channels)
            for m in range(desc.mips)
        ]
    return shapes


class CorruptEntryError(Exception):
    pass


def _member(name: str, mip: int) -> str:
    return f"{name}_mip{mip}"


class IBLCache:
    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else default_cache_dir()

    def entry(self, key: str) -> Path:
        return self.root / f"{key}{ENTRY_SUFFIX}"

    def load(self, key: str, params: BakeParams) -> dict[str, list[np.ndarray]] | None:
        """The stored images, or None on a miss (a missing, damaged or foreign entry)."""
        path = self.entry(key)
        payload = read_verified(path)
        if payload is None:
            return None
        try:
            images = _decode(payload, params)
        except (CorruptEntryError, ValueError, KeyError, TypeError, EOFError, OSError,
                zipfile.BadZipFile) as exc:
            # sealed and whole, so written by another format or bake under this key: the
            # rebake overwrites it
            log.warning("IBL cache: entry %s is unusable (%s); it will be rebaked", path, exc)
            return None
        log.info("IBL cache: hit %s", path)
        return images

    def store(
        self, key: str, params: BakeParams, images: dict[str, list[np.ndarray]]
    ) -> Path:
        """Write an entry atomically; returns its file. Raises ``OSError`` when the cache
        folder cannot be written."""
        path = self.entry(key)
        write_atomic(path, _encode(params, images))
        return path


def _encode(params: BakeParams, images: dict[str, list[np.ndarray]]) -> bytes:
    manifest = json.dumps({"version": FORMAT_VERSION, "params": params.as_dict()})
    arrays = {_MANIFEST: np.frombuffer(manifest.encode(), np.uint8)}
    for name in IMAGE_NAMES:
        for mip, array in enumerate(images[name]):
            arrays[_member(name, mip)] = np.ascontiguousarray(array, np.float16)
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _decode(payload: bytes, params: BakeParams) -> dict[str, list[np.ndarray]]:
    expected = expected_shapes(params)
    with np.load(io.BytesIO(payload), allow_pickle=False) as npz:
        manifest = json.loads(npz[_MANIFEST].tobytes())
        if manifest.get("version") != FORMAT_VERSION or manifest.get("params") != params.as_dict():
            raise CorruptEntryError("manifest does not match this bake")
        members = {_member(n, m) for n, shapes in expected.items() for m in range(len(shapes))}
        if set(npz.files) != members | {_MANIFEST}:
            raise CorruptEntryError("the entry holds the wrong images")
        images: dict[str, list[np.ndarray]] = {}
        for name in IMAGE_NAMES:
            mips = []
            for mip, shape in enumerate(expected[name]):
                array = npz[_member(name, mip)]
                if array.dtype != np.float16 or array.shape != shape:
                    raise CorruptEntryError(f"{_member(name, mip)}: {array.dtype} {array.shape}")
                mips.append(array)
            images[name] = mips
    return images
