"""Pass plugins shipped with Himalaya; importing this package registers them."""

from himalaya.passes import examples, raster, tonemap

__all__ = ["examples", "raster", "tonemap"]
