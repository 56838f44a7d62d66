"""Lightmap UVs: unwrapping meshes that bring no TEXCOORD_1 (xatlas, ``unwrap``) and
laying out every instance's rectangle on atlas pages (``layout.prepare_lightmap_uvs``).
The bake path and the raster path both place texels through ``prepare_lightmap_uvs``, so
a bake and the frame that reads it agree."""
