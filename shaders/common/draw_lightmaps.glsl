// Where each draw reads its baked light in the raster path (DRAW_LIGHTMAP of
// himalaya/scene/gpu/layout.py), indexed by the draw and reached by device address.
#ifndef HIMALAYA_DRAW_LIGHTMAPS_GLSL
#define HIMALAYA_DRAW_LIGHTMAPS_GLSL

#extension GL_EXT_buffer_reference : require

struct DrawLightmap {
    vec4 scale_offset;  // page uv = uv1 * xy + zw
    uint page;          // layer of the lightmap images
    uint lightmapped;   // 0: no lightmap texels (no surface area)
};

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer DrawLightmaps {
    DrawLightmap rows[];
};

#endif
