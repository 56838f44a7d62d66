"""Pass plugins shipped with Himalaya; importing this package registers them."""

from himalaya.passes import (
    bake,
    examples,
    ibl,
    post,
    raster,
    reference_ao,
    reference_pt,
    screen,
    textures,
    tonemap,
    ui,
)

__all__ = ["bake", "examples", "ibl", "post", "raster", "reference_ao", "reference_pt", "screen",
           "textures", "tonemap", "ui"]
