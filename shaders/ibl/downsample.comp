#version 460
// One cube mip from the one above: each texel is the solid-angle weighted mean of its
// 2x2 children, so the integral of radiance over the sphere is the same at every mip.
#include "cube.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0, rgba16f) uniform readonly image2DArray u_src;
layout(set = 2, binding = 1, rgba16f) uniform writeonly image2DArray u_dst;

void main() {
    uvec3 id = gl_GlobalInvocationID;
    uint size = uint(imageSize(u_dst).x);
    if (id.x >= size || id.y >= size) return;
    // the children 2 id + (0|1) tile a face twice this size (the chain is a power of 2)
    uint src_size = 2u * size;
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (uint j = 0u; j < 2u; ++j) {
        for (uint i = 0u; i < 2u; ++i) {
            uvec2 child = 2u * id.xy + uvec2(i, j);
            float w = cube_texel_solid_angle(child, src_size);
            sum += imageLoad(u_src, ivec3(child, id.z)).rgb * w;
            weight += w;
        }
    }
    imageStore(u_dst, ivec3(id), vec4(sum / weight, 1.0));
}
