#version 460
// Copies every field of DrawLightmap rows[0] (draw_lightmaps.glsl), in declaration
// order, into a float buffer so a test can check DRAW_LIGHTMAP's offsets.
#include "draw_lightmaps.glsl"

layout(local_size_x = 1) in;
layout(set = 2, binding = 0, std430) writeonly buffer Out { float v[]; } o;
layout(set = 2, binding = 1, std430) readonly buffer Table { DrawLightmap rows[]; } table;

void main() {
    DrawLightmap r = table.rows[0];
    for (int i = 0; i < 4; ++i) o.v[i] = r.scale_offset[i];
    o.v[4] = float(r.page);
    o.v[5] = float(r.lightmapped);
}
