#version 460
// Procedural test images: a gradient, a checkerboard, or per-frame white noise.
#include "frame.glsl"
#include "hash.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
#ifndef OUT_FORMAT
#define OUT_FORMAT rgba16f
#endif
layout(set = 2, binding = 0, OUT_FORMAT) uniform writeonly image2D u_out;

#include "params/pattern.glsl"

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_out);
    if (any(greaterThanEqual(p, size))) return;
    float t;
    uint cell = uint(u_params.cell);
    if (u_params.kind == PATTERN_KIND_GRADIENT) {
        t = (float(p.x) + 0.5) / float(size.x);
    } else if (u_params.kind == PATTERN_KIND_CHECKER) {
        t = float(((uint(p.x) / cell) + (uint(p.y) / cell)) & 1u);
    } else {
        uint h = pcg_hash(uint(p.x) + uint(size.x) * (uint(p.y) + uint(size.y) * (g_frame.frame + uint(u_params.seed))));
        t = float(h >> 8) * (1.0 / 16777216.0);
    }
    imageStore(u_out, p, mix(u_params.color_a, u_params.color_b, t));
}
