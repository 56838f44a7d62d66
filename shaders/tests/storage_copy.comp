#version 460
// Test-only pass of tests/gpu/test_random_order.py: copies a storage image texel by
// texel, so its reader and its producer share the GENERAL layout.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0, rgba16f) uniform readonly image2D u_src;
layout(set = 2, binding = 1, rgba16f) uniform writeonly image2D u_out;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(u_out)))) return;
    imageStore(u_out, p, imageLoad(u_src, p));
}
