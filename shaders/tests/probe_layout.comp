#version 460
// Copies every field of ReflectionProbe probes[0] (probes.glsl), in declaration order,
// into a float buffer so a test can check REFLECTION_PROBE's offsets.
#include "probes.glsl"

layout(local_size_x = 1) in;
layout(set = 2, binding = 0, std430) writeonly buffer Out { float v[]; } o;
layout(set = 2, binding = 1, std430) readonly buffer Table { ReflectionProbe probes[]; } table;

void main() {
    ReflectionProbe p = table.probes[0];
    for (int i = 0; i < 4; ++i) {
        o.v[i] = p.position[i];
        o.v[4 + i] = p.box_min[i];
        o.v[8 + i] = p.box_max[i];
    }
    for (int k = 0; k < 9; ++k) {
        for (int i = 0; i < 4; ++i) o.v[12 + 4 * k + i] = p.irradiance[k][i];
    }
}
