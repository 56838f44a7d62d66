"""Lightmap UV unwrapping of one mesh with xatlas, cached by the mesh's content.

All primitives of a mesh are charted and packed together: an instance of the mesh gets
one rectangle of the atlas, and its primitives share it. xatlas splits vertices along
chart seams, so an unwrap gives each primitive a new vertex list (``vertex_map``: the
source vertex of each new one), new indices and the UVs in [0, 1] of the mesh's atlas
of ``width`` x ``height`` texels. The result depends only on the geometry and the two
knobs, so it is cached on disk: unwrapping is the slowest part of preparing a bake and
the raster path redoes it for every scene it loads with a bake.
"""

from __future__ import annotations

import hashlib
import io
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xatlas

from himalaya.rhi.cache_files import cache_root, read_verified, write_atomic
from himalaya.scene.scene_data import Primitive

log = logging.getLogger("himalaya.lightmap")

# bump when the unwrap's options or its output change meaning: old entries become misses
UNWRAP_VERSION = 1
ENTRY_SUFFIX = ".uv2"


@dataclass(frozen=True)
class UnwrappedPrimitive:
    vertex_map: np.ndarray  # (M,) uint32: the source vertex of each new vertex
    indices: np.ndarray  # (3T,) uint32 into the new vertices, triangles in source order
    uv: np.ndarray  # (M, 2) float32 in [0, 1] of the mesh's atlas


@dataclass(frozen=True)
class MeshUnwrap:
    width: int  # texels of the mesh's atlas at the density it was unwrapped for
    height: int
    primitives: tuple[UnwrappedPrimitive, ...]


def default_cache_dir() -> Path:
    return cache_root("lightmap_uv")


def unwrap_key(primitives: Sequence[Primitive], texels_per_unit: float, padding: int) -> str:
    h = hashlib.sha256()
    h.update(f"himalaya-uv2/{UNWRAP_VERSION}/xatlas-{xatlas.__version__}".encode())
    h.update(repr((round(float(texels_per_unit), 6), int(padding))).encode())
    for p in primitives:
        for a in (p.positions, p.normals, p.indices):
            h.update(repr(a.shape).encode())
            h.update(np.ascontiguousarray(a).data)
    return h.hexdigest()


def unwrap_mesh(
    primitives: Sequence[Primitive], texels_per_unit: float, padding: int,
    cache_dir: Path | None = None,
) -> MeshUnwrap:
    """The unwrap of ``primitives`` (object space) at ``texels_per_unit``, from the cache
    when it holds one; ``cache_dir=None`` uses the user's cache folder."""
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    entry = root / f"{unwrap_key(primitives, texels_per_unit, padding)}{ENTRY_SUFFIX}"
    payload = read_verified(entry)
    if payload is not None:
        cached = _decode(payload, len(primitives))
        if cached is not None:
            return cached
        log.warning("%s: not a lightmap UV entry of this version; unwrapping again", entry)
    result = _unwrap(primitives, texels_per_unit, padding)
    try:
        write_atomic(entry, _encode(result))
    except OSError as e:  # a read-only cache costs time, never the result
        log.warning("could not cache the lightmap UVs in %s: %s", entry, e)
    return result


def _unwrap(primitives: Sequence[Primitive], texels_per_unit: float, padding: int) -> MeshUnwrap:
    atlas = xatlas.Atlas()
    for p in primitives:
        atlas.add_mesh(np.ascontiguousarray(p.positions, dtype=np.float32),
                       np.ascontiguousarray(p.indices.reshape(-1, 3), dtype=np.uint32),
                       np.ascontiguousarray(p.normals, dtype=np.float32))
    pack = xatlas.PackOptions()
    pack.texels_per_unit = float(texels_per_unit)
    pack.padding = int(padding)
    pack.bilinear = True  # a texel of border around charts, for bilinear lookups
    pack.resolution = 0  # the atlas is as large as the density asks
    atlas.generate(xatlas.ChartOptions(), pack)
    if atlas.atlas_count != 1:
        raise RuntimeError(f"xatlas made {atlas.atlas_count} atlases for one mesh; expected 1")
    out = []
    for i in range(len(primitives)):
        vertex_map, indices, uv = atlas.get_mesh(i)
        out.append(UnwrappedPrimitive(
            vertex_map.astype(np.uint32), indices.reshape(-1).astype(np.uint32),
            uv.astype(np.float32)))
    return MeshUnwrap(int(atlas.width), int(atlas.height), tuple(out))


def _encode(u: MeshUnwrap) -> bytes:
    arrays: dict[str, np.ndarray] = {"size": np.array([u.width, u.height], np.int64)}
    for i, p in enumerate(u.primitives):
        arrays[f"map{i}"], arrays[f"idx{i}"], arrays[f"uv{i}"] = p.vertex_map, p.indices, p.uv
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _decode(payload: bytes, count: int) -> MeshUnwrap | None:
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as z:
            w, h = (int(v) for v in z["size"])
            prims = tuple(UnwrappedPrimitive(z[f"map{i}"], z[f"idx{i}"], z[f"uv{i}"])
                          for i in range(count))
    except (KeyError, ValueError, OSError):
        return None
    return MeshUnwrap(w, h, prims)
