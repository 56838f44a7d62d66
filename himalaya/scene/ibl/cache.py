"""The disk cache of baked IBLs: one folder per content hash, float16 .npy per mip.

Layout of ``<root>/<key>/``: ``manifest.json`` (format version, bake parameters, and for
every file its image, mip, shape and SHA-256) and ``<image>_mip<m>.npy`` holding a
(layers, h, w, channels) float16 array, the GPU's texels bit for bit. An entry is
written to a temporary folder and renamed into place, so a reader never sees half of
one; one that fails any check on load is deleted and reported as a miss.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from himalaya.scene.ibl.images import IMAGE_NAMES, image_descs
from himalaya.scene.ibl.params import BakeParams

log = logging.getLogger("himalaya.ibl")

FORMAT_VERSION = 1
_MANIFEST = "manifest.json"
_CHANNELS = {"rgba16f": 4, "rg16f": 2}


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "himalaya" / "ibl"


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


class IBLCache:
    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else default_cache_dir()

    def entry(self, key: str) -> Path:
        return self.root / key

    def load(self, key: str, params: BakeParams) -> dict[str, list[np.ndarray]] | None:
        """The stored images, or None on a miss; a corrupt entry is deleted (a miss)."""
        folder = self.entry(key)
        if not folder.is_dir():
            return None
        try:
            images = self._read(folder, params)
        except (CorruptEntryError, OSError, ValueError, KeyError, TypeError) as exc:
            log.warning("IBL cache: entry %s is unusable (%s); it will be rebaked", folder, exc)
            shutil.rmtree(folder, ignore_errors=True)
            return None
        log.info("IBL cache: hit %s", folder)
        return images

    def _read(self, folder: Path, params: BakeParams) -> dict[str, list[np.ndarray]]:
        manifest = json.loads((folder / _MANIFEST).read_text())
        if manifest.get("version") != FORMAT_VERSION or manifest.get("params") != params.as_dict():
            raise CorruptEntryError("manifest does not match this bake")
        files = manifest.get("files")
        expected = expected_shapes(params)
        if not isinstance(files, dict) or set(files) != set(IMAGE_NAMES):
            raise CorruptEntryError("manifest lists the wrong images")
        images: dict[str, list[np.ndarray]] = {}
        for name in IMAGE_NAMES:
            entries = files[name]
            if len(entries) != len(expected[name]):
                raise CorruptEntryError(f"{name}: wrong number of mips")
            mips = []
            for entry, shape in zip(entries, expected[name], strict=True):
                raw = (folder / Path(entry["file"]).name).read_bytes()
                if hashlib.sha256(raw).hexdigest() != entry["sha256"]:
                    raise CorruptEntryError(f"{entry['file']}: checksum mismatch")
                array = np.load(io.BytesIO(raw), allow_pickle=False)
                if array.dtype != np.float16 or array.shape != shape:
                    raise CorruptEntryError(f"{entry['file']}: {array.dtype} {array.shape}")
                mips.append(array)
            images[name] = mips
        return images

    def store(
        self, key: str, params: BakeParams, images: dict[str, list[np.ndarray]]
    ) -> Path:
        """Write an entry atomically (temporary folder, then rename); returns its folder."""
        self.root.mkdir(parents=True, exist_ok=True)
        folder = self.entry(key)
        staging = Path(tempfile.mkdtemp(prefix=f".{key[:16]}.", dir=self.root))
        try:
            files: dict[str, list[dict[str, object]]] = {}
            for name in IMAGE_NAMES:
                files[name] = []
                for mip, array in enumerate(images[name]):
                    buffer = io.BytesIO()
                    np.save(buffer, np.ascontiguousarray(array, np.float16), allow_pickle=False)
                    raw = buffer.getvalue()
                    filename = f"{name}_mip{mip}.npy"
                    (staging / filename).write_bytes(raw)
                    files[name].append({
                        "file": filename,
                        "mip": mip,
                        "shape": list(array.shape),
                        "sha256": hashlib.sha256(raw).hexdigest(),
                    })
            manifest = {"version": FORMAT_VERSION, "params": params.as_dict(), "files": files}
            (staging / _MANIFEST).write_text(json.dumps(manifest, indent=1))
            if folder.exists():
                shutil.rmtree(folder)
            try:
                staging.rename(folder)
            except OSError:
                if not folder.is_dir():  # not a concurrent writer of the same entry
                    raise
        finally:
            if staging.exists():
                shutil.rmtree(staging, ignore_errors=True)
        return folder
