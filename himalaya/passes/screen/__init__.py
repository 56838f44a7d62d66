"""Screen-space effects of the raster path, in compute: the depth pyramid, ground-truth
ambient occlusion (GTAO) with its spatial and temporal filters, and contact shadows."""

from himalaya.passes.screen import ao_filter, ao_temporal, contact_shadows, depth_pyramid, gtao

__all__ = ["ao_filter", "ao_temporal", "contact_shadows", "depth_pyramid", "gtao"]
