"""Lightmap atlas layout: every instance of a static mesh gets a rectangle on a page.

A mesh is unwrapped once (or keeps the TEXCOORD_1 its file brings); each instance then
maps the mesh's [0, 1] lightmap UVs into its own rectangle with a scale and an offset,
so instances share geometry and only the per-instance placement differs. All instances of
a mesh get the rectangle of its largest instance, which keeps the padding between charts
exact (an unwrap's padding is in texels of its own size) at the price of more texels for
the smaller copies. Rectangles are packed onto pages with ``rectpack`` (no rotation: the
raster path's lookup is a scale and an offset), each with ``padding`` texels of gutter.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import rectpack

from himalaya.scene.lightmap.params import LightmapUVParams
from himalaya.scene.lightmap.placement import InstancePlacement, LightmapLayout
from himalaya.scene.lightmap.unwrap import MeshUnwrap, unwrap_mesh
from himalaya.scene.scene_data import Mesh, Primitive, SceneData

log = logging.getLogger("himalaya.lightmap")

# an unwrap's size is close to linear in its density but not exactly: a few shrinking
# steps bring an oversized mesh under the page size
_SHRINK_STEPS = 6


@dataclass(frozen=True)
class LightmapScene:
    scene: SceneData  # lightmap UVs in uv1 of every lightmapped mesh; .lightmap is layout
    layout: LightmapLayout
    unwrapped: tuple[int, ...]  # meshes unwrapped here; the others kept their TEXCOORD_1
    density: tuple[float, ...]  # per mesh: texels per metre its largest instance got


def prepare_lightmap_uvs(
    scene: SceneData, params: LightmapUVParams | None = None, cache_dir: Path | None = None,
) -> LightmapScene:
    """Lightmap UVs for every mesh the scene's instances use, and the pages' layout."""
    params = params or LightmapUVParams()
    limit = params.page_size - 2 * params.padding
    largest_area: dict[int, float] = {}  # per mesh: the world area of its largest instance
    for inst in scene.instances:
        if inst.dynamic:  # lit by the probes, never baked
            continue
        area = _world_area(scene.meshes[inst.mesh], inst.transform)
        largest_area[inst.mesh] = max(area, largest_area.get(inst.mesh, 0.0))
    meshes = list(scene.meshes)
    sizes: dict[int, tuple[int, int]] = {}
    unwrapped: list[int] = []
    density = [0.0] * len(scene.meshes)
    for m, largest in sorted(largest_area.items()):
        mesh = scene.meshes[m]
        if largest <= 0.0:
            continue
        if _keeps_file_uvs(mesh):
            sizes[m], density[m] = _file_uv_size(mesh, largest, params.texel_density, limit)
            continue
        unwrap, density[m] = _unwrap_to_fit(mesh, largest, params, limit, cache_dir)
        meshes[m] = _with_lightmap_uvs(mesh, unwrap)
        sizes[m] = (unwrap.width, unwrap.height)
        unwrapped.append(m)
    layout = _pack(scene, sizes, params)
    prepared = replace(scene, meshes=meshes, lightmap=layout)
    return LightmapScene(prepared, layout, tuple(unwrapped), tuple(density))


def _world_area(mesh: Mesh, transform: np.ndarray) -> float:
    total = 0.0
    for p in mesh.primitives:
        world = p.positions.astype(np.float64) @ transform[:3, :3].T
        total += _triangle_areas(world, p.indices).sum()
    return float(total)


def _triangle_areas(points: np.ndarray, indices: np.ndarray) -> np.ndarray:
    tri = points[indices.reshape(-1, 3).astype(np.int64)]
    a, b = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    if points.shape[1] == 2:  # UVs: the cross product's z
        return 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    return 0.5 * np.linalg.norm(np.cross(a, b), axis=1)


def _keeps_file_uvs(mesh: Mesh) -> bool:
    """A mesh keeps the TEXCOORD_1 its file brings when every primitive has one inside
    [0, 1] (a lightmap UV set); otherwise it is unwrapped, and says what it replaces."""
    brought = [p.uv1_from_file for p in mesh.primitives]
    if not any(brought):
        return False
    inside = all(p.uv1.size == 0 or (p.uv1.min() >= -1e-4 and p.uv1.max() <= 1.0 + 1e-4)
                 for p in mesh.primitives)
    if all(brought) and inside:
        return True
    why = ("some of its primitives have none" if not all(brought)
           else "its TEXCOORD_1 leaves [0, 1], so it is not a lightmap UV set")
    log.warning("mesh %r: unwrapping lightmap UVs although it brings TEXCOORD_1 (%s); "
                "the lightmap UVs replace TEXCOORD_1 for rendering", mesh.name, why)
    return False


def _file_uv_size(mesh: Mesh, world_area: float, texel_density: float,
                  limit: int) -> tuple[tuple[int, int], float]:
    uv_area = sum(float(_triangle_areas(p.uv1.astype(np.float64), p.indices).sum())
                  for p in mesh.primitives)
    if uv_area <= 0.0:
        raise ValueError(f"mesh {mesh.name!r}: its TEXCOORD_1 covers no area")
    # texels the surface asks for, spread over the part of [0,1]^2 the UVs cover
    side = texel_density * math.sqrt(world_area / uv_area)
    if side > limit:
        log.warning("mesh %r: its lightmap at %.3g texels/m needs %d texels a side; "
                    "the page holds %d, so it gets %.3g texels/m", mesh.name, texel_density,
                    math.ceil(side), limit, texel_density * limit / side)
        side = float(limit)
    size = max(1, math.ceil(side))
    return (size, size), size * math.sqrt(uv_area / world_area)


def _unwrap_to_fit(mesh: Mesh, world_area: float, params: LightmapUVParams, limit: int,
                   cache_dir: Path | None) -> tuple[MeshUnwrap, float]:
    object_area = sum(float(_triangle_areas(p.positions.astype(np.float64), p.indices).sum())
                      for p in mesh.primitives)
    # object-space density that gives the largest instance the asked world density
    scale = math.sqrt(world_area / object_area) if object_area > 0.0 else 1.0
    texels_per_unit = params.texel_density * scale
    for _ in range(_SHRINK_STEPS):
        unwrap = unwrap_mesh(mesh.primitives, texels_per_unit, params.padding, cache_dir)
        longest = max(unwrap.width, unwrap.height)
        if longest <= limit:
            return unwrap, texels_per_unit / scale
        texels_per_unit *= 0.95 * limit / longest
    raise ValueError(f"mesh {mesh.name!r}: its lightmap does not fit a page of "
                     f"{params.page_size} texels; raise page_size")


def _with_lightmap_uvs(mesh: Mesh, unwrap: MeshUnwrap) -> Mesh:
    prims = []
    for p, u in zip(mesh.primitives, unwrap.primitives, strict=True):
        v = u.vertex_map.astype(np.int64)
        prims.append(Primitive(
            positions=p.positions[v], normals=p.normals[v], tangents=p.tangents[v],
            uv0=p.uv0[v], uv1=u.uv, colors=p.colors[v], indices=u.indices,
            material=p.material, uv1_from_file=False))
    return Mesh(mesh.name, prims)


def _pack(scene: SceneData, sizes: dict[int, tuple[int, int]],
          params: LightmapUVParams) -> LightmapLayout:
    gutter = params.padding
    packer = rectpack.newPacker(
        mode=rectpack.PackingMode.Offline, bin_algo=rectpack.PackingBin.BFF,
        pack_algo=rectpack.MaxRectsBssf, sort_algo=rectpack.SORT_AREA, rotation=False)
    packer.add_bin(params.page_size, params.page_size, count=float("inf"))
    wanted = 0
    for index, inst in enumerate(scene.instances):
        if inst.mesh in sizes and not inst.dynamic:
            w, h = sizes[inst.mesh]
            packer.add_rect(w + 2 * gutter, h + 2 * gutter, index)
            wanted += 1
    packer.pack()
    placements: list[InstancePlacement | None] = [None] * len(scene.instances)
    for page, x, y, w, h, index in packer.rect_list():
        placements[index] = InstancePlacement(index, page, x + gutter, y + gutter,
                                              w - 2 * gutter, h - 2 * gutter)
    placed = sum(p is not None for p in placements)
    if placed != wanted:  # rectpack leaves out what cannot fit: never expected here
        raise RuntimeError(f"lightmap layout placed {placed} of {wanted} instances")
    return LightmapLayout(params.page_size, len(packer), tuple(placements))
