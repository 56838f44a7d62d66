"""Small passes that exercise the graph: a raster triangle, procedural patterns, blending
and temporal accumulation. The example pipelines under pipelines/examples/ use them."""

from himalaya.passes.examples import blend, pattern, temporal_blend, triangle

__all__ = ["blend", "pattern", "temporal_blend", "triangle"]
