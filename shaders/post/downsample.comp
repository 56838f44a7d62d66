#version 460
// dst = the 13-tap downsample of src (mip_filter.glsl); dst is half src's size or so.
#include "mip_filter.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_src;
layout(set = 2, binding = 1, rgba16f) uniform writeonly image2D u_dst;

#include "params/downsample.glsl"

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_dst);
    if (any(greaterThanEqual(p, size))) return;
    vec2 uv = (vec2(p) + 0.5) / vec2(size);
    vec2 texel = 1.0 / vec2(textureSize(u_src, 0));
    imageStore(u_dst, p, downsample_13(u_src, uv, texel, u_params.karis != 0u));
}
