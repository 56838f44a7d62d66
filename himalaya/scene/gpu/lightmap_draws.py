"""The lightmapped draws of a scene as tables: for the bake (LIGHTMAP_DRAW) which draw,
where its triangles start in the lightmap triangle numbering, and its instance's page
and scale-offset; for the raster path (DRAW_LIGHTMAP) every draw's page and
scale-offset, by draw. Pure numpy; GpuScene uploads them when the scene has a lightmap
layout."""

from __future__ import annotations

import numpy as np

from himalaya.scene.gpu.layout import DRAW_LIGHTMAP, LIGHTMAP_DRAW
from himalaya.scene.lightmap.placement import LightmapLayout

# a texel's coverage key keeps 24 bits for the triangle (shaders/bake/lightmap_coverage.comp)
MAX_TRIANGLES = 1 << 24


def lightmap_draw_table(draws: np.ndarray, layout: LightmapLayout) -> np.ndarray:
    """One row per draw whose instance has a placement, in draw order."""
    rows = []
    first = 0
    for index, d in enumerate(draws):
        placement = layout.placements[int(d["instance"])]
        triangles = int(d["index_count"]) // 3
        if placement is None or triangles == 0:
            continue
        rows.append((index, first, triangles, placement.page,
                     placement.scale_offset(layout.page_size)))
        first += triangles
    if first > MAX_TRIANGLES:
        raise ValueError(f"the lightmapped draws hold {first} triangles; the lightmap "
                         f"passes number at most {MAX_TRIANGLES}")
    table = np.zeros(len(rows), LIGHTMAP_DRAW)
    for i, (draw, start, count, page, st) in enumerate(rows):
        table[i] = (draw, start, count, page, st)
    return table


def draw_lightmap_table(draws: np.ndarray, layout: LightmapLayout) -> np.ndarray:
    """One row per draw, in draw order; ``lightmapped`` 0 where its instance has no
    placement (no surface area)."""
    table = np.zeros(len(draws), DRAW_LIGHTMAP)
    for row, d in zip(table, draws, strict=True):
        placement = layout.placements[int(d["instance"])]
        if placement is not None:
            row["scale_offset"] = placement.scale_offset(layout.page_size)
            row["page"] = placement.page
            row["lightmapped"] = 1
    return table
