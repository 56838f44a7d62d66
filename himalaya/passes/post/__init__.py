"""Full-screen passes in compute that work on image pyramids: the downsample and upsample
halves of a mip chain (bloom, blurred copies of the frame)."""

from himalaya.passes.post import downsample, upsample

__all__ = ["downsample", "upsample"]
