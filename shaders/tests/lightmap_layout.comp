#version 460
// Copies every field of LightmapDraw rows[0] (lightmap.glsl), in declaration order, into
// a float buffer so a test can check LIGHTMAP_DRAW's offsets.
#extension GL_EXT_nonuniform_qualifier : require
#include "rt_scene.glsl"
#include "scene.glsl"
#include "lightmap.glsl"

layout(local_size_x = 1) in;
layout(set = 2, binding = 0, std430) writeonly buffer Out { float v[]; } o;
layout(set = 2, binding = 1, std430) readonly buffer Table { LightmapDraw rows[]; } table;

void main() {
    LightmapDraw r = table.rows[0];
    o.v[0] = float(r.draw);
    o.v[1] = float(r.first_triangle);
    o.v[2] = float(r.triangles);
    o.v[3] = float(r.page);
    for (int i = 0; i < 4; ++i) o.v[4 + i] = r.scale_offset[i];
}
