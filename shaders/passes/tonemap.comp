#version 460
// Exposure and tonemapping of linear HDR radiance into a display-referred sRGB image.
#include "color.glsl"
#include "frame.glsl"
#include "params/tonemap.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_color;
layout(set = 2, binding = 1, rgba8) uniform writeonly image2D u_ldr;


void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_ldr);
    if (any(greaterThanEqual(p, size))) return;
    vec4 hdr = texelFetch(u_color, p, 0);
    // the compensation in EV on top of the frame's metered exposure (or of none)
    float scale = exp2(u_params.exposure) * (u_params.metered != 0u ? g_frame.exposure : 1.0);
    vec3 c = sanitize(hdr.rgb) * scale;
    vec3 mapped = u_params.operator == TONEMAP_OPERATOR_ACES ? aces_fitted(c) : clamp(c, 0.0, 1.0);
    imageStore(u_ldr, p, vec4(linear_to_srgb(mapped), 1.0));
}
