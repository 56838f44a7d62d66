"""Lightmap UVs: unwrapping meshes that bring no TEXCOORD_1 (xatlas) and laying out
every instance's rectangle on atlas pages. The bake path and the raster path both place
texels through ``prepare_lightmap_uvs``, so a bake and the frame that reads it agree."""

from himalaya.scene.lightmap.layout import (
    InstancePlacement,
    LightmapLayout,
    LightmapScene,
    prepare_lightmap_uvs,
)
from himalaya.scene.lightmap.params import LightmapUVParams

__all__ = [
    "InstancePlacement",
    "LightmapLayout",
    "LightmapScene",
    "LightmapUVParams",
    "prepare_lightmap_uvs",
]
