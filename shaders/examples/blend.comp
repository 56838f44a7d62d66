#version 460
// out = a * weight_a + b * weight_b
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_a;
layout(set = 2, binding = 1) uniform sampler2D u_b;
layout(set = 2, binding = 2, rgba16f) uniform writeonly image2D u_out;
#include "params/blend.glsl"

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_out);
    if (any(greaterThanEqual(p, size))) return;
    // The inputs may differ in size from the output: sample at the same relative position.
    vec2 uv = (vec2(p) + 0.5) / vec2(size);
    vec4 a = textureLod(u_a, uv, 0.0);
    vec4 b = textureLod(u_b, uv, 0.0);
    imageStore(u_out, p, a * u_params.weight_a + b * u_params.weight_b);
}
