#version 460
// Irradiance / pi for every normal: the cosine-weighted mean of the radiance, integrated
// over every texel of a small mip of the environment (a deterministic quadrature: no
// noise and no ringing, unlike Monte Carlo or order-2 SH, and cheap because the cosine
// lobe is so wide that a 32^2-per-face source resolves it). The weight sum stands in for
// pi, so the quadrature is exact for a constant environment.
#include "cube.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2DArray u_source;  // one environment mip
layout(set = 2, binding = 1, rgba16f) uniform writeonly image2DArray u_irradiance;

void main() {
    uvec3 id = gl_GlobalInvocationID;
    uint size = uint(imageSize(u_irradiance).x);
    if (id.x >= size || id.y >= size) return;
    uint source_size = uint(textureSize(u_source, 0).x);  // the view is that one mip
    vec3 n = cube_texel_direction(id.z, id.xy, size);
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (uint face = 0u; face < 6u; ++face) {
        for (uint y = 0u; y < source_size; ++y) {
            for (uint x = 0u; x < source_size; ++x) {
                uvec2 p = uvec2(x, y);
                float w = max(dot(n, cube_texel_direction(face, p, source_size)), 0.0);
                if (w == 0.0) continue;
                w *= cube_texel_solid_angle(p, source_size);
                sum += texelFetch(u_source, ivec3(p, face), 0).rgb * w;
                weight += w;
            }
        }
    }
    imageStore(u_irradiance, ivec3(id), vec4(sum / weight, 1.0));
}
