#version 460
// Resolve of a multisampled HDR image into a single-sampled one (box filter; NaN-free).
// SAMPLES == 1 copies: the pipeline keeps its shape whatever the MSAA setting.
#include "color.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
#if SAMPLES > 1
layout(set = 2, binding = 0) uniform sampler2DMS u_color;
#else
layout(set = 2, binding = 0) uniform sampler2D u_color;
#endif
layout(set = 2, binding = 1, rgba16f) uniform writeonly image2D u_out;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(u_out)))) return;
#if SAMPLES > 1
    vec4 sum = vec4(0.0);
    for (int i = 0; i < SAMPLES; ++i) {
        vec4 c = texelFetch(u_color, p, i);
        sum += vec4(sanitize(c.rgb), c.a);
    }
    vec4 result = sum / float(SAMPLES);
#else
    vec4 c = texelFetch(u_color, p, 0);
    vec4 result = vec4(sanitize(c.rgb), c.a);
#endif
    imageStore(u_out, p, result);
}
