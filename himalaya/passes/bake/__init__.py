"""The bake path's passes: lightmap texel coverage and the texel G-buffer (so far)."""

from himalaya.passes.bake import lightmap_coverage, lightmap_gbuffer

__all__ = ["lightmap_coverage", "lightmap_gbuffer"]
