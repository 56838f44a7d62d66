"""Texture preparation (mips + compression) behind a KTX2 cache keyed by content.

A texture's cache entry is one KTX2 file named by a hash of the image's content hash,
its usage, its colour encoding, whether it is compressed and ``CACHE_VERSION``; bump the
version whenever the output of the pipeline changes. Files are written and verified by
``himalaya.rhi.cache_files`` and carry their key; a file that fails to read or verify is
rebuilt instead of trusted.

The seal is embedded, a KTX2 key/value entry (``himalaya.seal``) holding the file's
length and blake2b digest, rather than a header: the entries stay plain KTX2 files that
a user can open in any KTX2 viewer, and one file per entry keeps the write atomic (a
sidecar would be a second file that a reader could pair with another write's texture).
"""

from __future__ import annotations

import hashlib
import logging
import multiprocessing
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from himalaya.rhi.cache_files import SEAL_PLACEHOLDER, cache_root, read_verified, write_atomic
from himalaya.scene.scene_data import ImageData
from himalaya.scene.textures.compress import TextureUsage, compress_level, texture_format
from himalaya.scene.textures.ktx2 import Ktx2Error, Ktx2Image, decode_ktx2, encode_ktx2
from himalaya.scene.textures.mips import generate_mips

log = logging.getLogger("himalaya.textures")

# 2: the level checksum became a seal over the whole file (old entries are not read)
CACHE_VERSION = 2
_KEY = "himalaya.key"
_SEAL = "himalaya.seal"
_WRITER = b"himalaya texture cache\0"


@dataclass
class PreparedTexture:
    format: str  # short name from himalaya.rhi.formats
    width: int
    height: int
    levels: list[bytes]  # level 0 first, tightly packed
    from_cache: bool

    @property
    def mips(self) -> int:
        return len(self.levels)


TextureRequest = tuple[ImageData, TextureUsage, bool]  # image, usage, srgb


def default_cache_dir() -> Path:
    return cache_root("textures")


def _content_hash(image: ImageData) -> str:
    if image.content_hash:
        return image.content_hash
    # images made in code have no encoded bytes: hash the pixels themselves
    h = hashlib.sha256(repr(image.pixels.shape).encode())
    h.update(np.ascontiguousarray(image.pixels).data)
    return h.hexdigest()


def cache_key(image: ImageData, usage: TextureUsage, srgb: bool, compress: bool) -> str:
    text = f"v{CACHE_VERSION}|{_content_hash(image)}|{usage}|srgb={srgb}|compress={compress}"
    return hashlib.sha256(text.encode()).hexdigest()


def build_levels(
    pixels: np.ndarray, usage: TextureUsage, srgb: bool, compress: bool
) -> tuple[str, list[bytes]]:
    """The uncached work: the format and every level's bytes."""
    fmt = texture_format(usage, srgb, compress)
    mips = generate_mips(pixels, srgb=srgb, normal_map=usage == "normal")
    return fmt, [compress_level(level, fmt, usage) for level in mips]


def _read_entry(path: Path, key: str) -> PreparedTexture | None:
    data = read_verified(path, how="embedded")
    if data is None:
        return None
    try:
        image = decode_ktx2(data)
        if image.metadata.get(_KEY) != key.encode() + b"\0":
            raise Ktx2Error("key mismatch")
    except Ktx2Error as exc:
        # sealed and whole, yet not this entry (copied under another name): rebuild over it
        log.warning("texture cache: %s is corrupt (%s); rebuilding", path, exc)
        return None
    return PreparedTexture(image.format, image.width, image.height, image.levels, True)


def _write_entry(path: Path, key: str, prepared: PreparedTexture) -> None:
    blob = encode_ktx2(
        Ktx2Image(
            prepared.format,
            prepared.width,
            prepared.height,
            prepared.levels,
            {
                "KTXwriter": _WRITER,
                _KEY: key.encode() + b"\0",
                _SEAL: SEAL_PLACEHOLDER + b"\0",
            },
        )
    )
    write_atomic(path, blob, how="embedded")


def _build_and_store(
    pixels: np.ndarray, usage: TextureUsage, srgb: bool, compress: bool, path: Path, key: str
) -> PreparedTexture:
    fmt, levels = build_levels(pixels, usage, srgb, compress)
    h, w = pixels.shape[:2]
    prepared = PreparedTexture(fmt, w, h, levels, from_cache=False)
    try:
        _write_entry(path, key, prepared)
    except OSError as exc:  # a read-only or full cache must not stop the scene loading
        log.warning("texture cache: cannot write %s (%s)", path, exc)
    return prepared


def _entry_path(cache_dir: Path | None, key: str) -> Path:
    return (cache_dir or default_cache_dir()) / f"{key}.ktx2"


def prepare_texture(
    image: ImageData,
    *,
    usage: TextureUsage,
    srgb: bool,
    compress: bool = True,
    cache_dir: Path | None = None,
) -> PreparedTexture:
    """Mips and (optionally) BC compression of ``image`` for ``usage``, from the cache
    when an entry for the same content and settings exists."""
    texture_format(usage, srgb, compress)  # reject bad combinations before any work
    key = cache_key(image, usage, srgb, compress)
    path = _entry_path(cache_dir, key)
    cached = _read_entry(path, key)
    if cached is not None:
        return cached
    return _build_and_store(image.pixels, usage, srgb, compress, path, key)


def prepare_textures(
    requests: Sequence[TextureRequest],
    *,
    compress: bool = True,
    cache_dir: Path | None = None,
    workers: int = 2,
    progress: bool = True,
) -> list[PreparedTexture]:
    """``prepare_texture`` for each (image, usage, srgb), in order. Entries already cached
    are read quietly; the rest are built in up to ``workers`` processes behind a progress
    bar. Identical requests are built once and share one result."""
    keys = []
    for image, usage, srgb in requests:
        texture_format(usage, srgb, compress)
        keys.append(cache_key(image, usage, srgb, compress))
    results: dict[str, PreparedTexture] = {}
    missing: dict[str, TextureRequest] = {}
    for key, request in zip(keys, requests, strict=True):
        if key in results or key in missing:
            continue
        cached = _read_entry(_entry_path(cache_dir, key), key)
        if cached is not None:
            results[key] = cached
        else:
            missing[key] = request
    if missing:
        results.update(_build_missing(missing, compress, cache_dir, workers, progress))
    return [results[key] for key in keys]


def _pool_context() -> multiprocessing.context.BaseContext:
    # Fork on Linux: "spawn" re-runs the caller's __main__ script in every worker, which
    # breaks (or worse, repeats the side effects of) scripts without a __main__ guard. The
    # children only run numpy and etcpak and leave through os._exit, so they never touch
    # the parent's Vulkan objects or its other threads' state.
    method = "fork" if sys.platform.startswith("linux") else "spawn"
    return multiprocessing.get_context(method)


def _build_missing(
    missing: dict[str, TextureRequest],
    compress: bool,
    cache_dir: Path | None,
    workers: int,
    progress: bool,
) -> dict[str, PreparedTexture]:
    bar = tqdm(total=len(missing), desc="preparing textures", unit="tex", disable=not progress)
    done: dict[str, PreparedTexture] = {}
    try:
        jobs = {
            key: (image.pixels, usage, srgb, compress, _entry_path(cache_dir, key), key)
            for key, (image, usage, srgb) in missing.items()
        }
        count = min(workers, len(jobs))
        if count <= 1:
            for key, job in jobs.items():
                done[key] = _build_and_store(*job)
                bar.update()
            return done
        # biggest first, so a large texture does not start last and run alone
        order = sorted(jobs, key=lambda k: jobs[k][0].size, reverse=True)
        with ProcessPoolExecutor(count, mp_context=_pool_context()) as pool:
            futures = {pool.submit(_build_and_store, *jobs[key]): key for key in order}
            for future in as_completed(futures):
                done[futures[future]] = future.result()
                bar.update()
        return done
    finally:
        bar.close()
