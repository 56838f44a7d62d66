#version 460
// Test-only pass of tests/gpu/test_internal.py: step 0 copies src into the pass's
// internal scratch image, step 1 writes twice the scratch to out.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_src;
layout(set = 2, binding = 1, rgba16f) uniform image2D u_scratch;
layout(set = 2, binding = 2, rgba16f) uniform writeonly image2D u_out;

layout(push_constant) uniform Push { uint step; } pc;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(u_out)))) return;
    if (pc.step == 0u) {
        imageStore(u_scratch, p, texelFetch(u_src, p, 0));
    } else {
        imageStore(u_out, p, 2.0 * imageLoad(u_scratch, p));
    }
}
