#version 460
// Procedural test images: a gradient, a checkerboard, or per-frame white noise.
#include "frame.glsl"
#include "hash.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
#ifndef OUT_FORMAT
#define OUT_FORMAT rgba16f
#endif
layout(set = 2, binding = 0, OUT_FORMAT) uniform writeonly image2D u_out;

layout(push_constant) uniform Push {
    vec4 color_a;
    vec4 color_b;
    uint kind;     // 0 gradient, 1 checker, 2 noise
    uint cell;     // checker cell size in pixels
    uint seed;
} pc;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_out);
    if (any(greaterThanEqual(p, size))) return;
    float t;
    if (pc.kind == 0u) {
        t = (float(p.x) + 0.5) / float(size.x);
    } else if (pc.kind == 1u) {
        t = float(((uint(p.x) / pc.cell) + (uint(p.y) / pc.cell)) & 1u);
    } else {
        uint h = pcg_hash(uint(p.x) + uint(size.x) * (uint(p.y) + uint(size.y) * (g_frame.frame + pc.seed)));
        t = float(h >> 8) * (1.0 / 16777216.0);
    }
    imageStore(u_out, p, mix(pc.color_a, pc.color_b, t));
}
