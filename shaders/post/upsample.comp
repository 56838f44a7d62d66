#version 460
// dst = dst * keep + weight * tent(src): the upsampling half of a mip chain, src being
// the next smaller level (mip_filter.glsl).
#include "mip_filter.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_src;
layout(set = 2, binding = 1, rgba16f) uniform image2D u_dst;

#include "params/upsample.glsl"

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_dst);
    if (any(greaterThanEqual(p, size))) return;
    vec2 uv = (vec2(p) + 0.5) / vec2(size);
    vec2 texel = 1.0 / vec2(textureSize(u_src, 0));
    vec4 up = upsample_tent(u_src, uv, texel, u_params.radius);
    vec4 here = hdr_sanitize(imageLoad(u_dst, p));
    imageStore(u_dst, p, min(here * u_params.keep + up * u_params.weight,
                             vec4(MIP_FILTER_HDR_MAX)));
}
