#version 460
// Equirect radiance -> cube mip 0, written to the environment and to mip 0 (the mirror
// lobe) of the prefiltered cube. Each cube texel averages k x k bilinear taps so an
// equirect finer than the cube is filtered rather than point-sampled.
#include "cube.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_equirect;  // texelFetch only
layout(set = 2, binding = 1, rgba16f) uniform writeonly image2DArray u_environment;
layout(set = 2, binding = 2, rgba16f) uniform writeonly image2DArray u_mirror;

#include "params/ibl_to_cube.glsl"

// Texel p of the equirect, continued across both seams: u wraps around, and a row past a
// pole is the mirrored row on the far side of it (half a turn away in u).
vec3 fetch(ivec2 p, ivec2 size) {
    if (p.y < 0) {
        p = ivec2(p.x + size.x / 2, -1 - p.y);
    } else if (p.y >= size.y) {
        p = ivec2(p.x + size.x / 2, 2 * size.y - 1 - p.y);
    }
    p.x = ((p.x % size.x) + size.x) % size.x;
    return texelFetch(u_equirect, p, 0).rgb;
}

vec3 sample_equirect(vec3 d) {
    ivec2 size = textureSize(u_equirect, 0);
    vec2 pos = direction_to_equirect(d) * vec2(size) - 0.5;
    ivec2 p = ivec2(floor(pos));
    vec2 f = pos - vec2(p);
    vec3 top = mix(fetch(p, size), fetch(p + ivec2(1, 0), size), f.x);
    vec3 bottom = mix(fetch(p + ivec2(0, 1), size), fetch(p + ivec2(1, 1), size), f.x);
    return mix(top, bottom, f.y);
}

void main() {
    uvec3 id = gl_GlobalInvocationID;
    uint size = uint(imageSize(u_environment).x);  // cube face size
    if (id.x >= size || id.y >= size) return;
    uint k = uint(max(u_params.subsamples, 1));  // taps per texel along each axis
    vec3 sum = vec3(0.0);
    for (uint j = 0u; j < k; ++j) {
        for (uint i = 0u; i < k; ++i) {
            vec2 st = (vec2(id.xy) + (vec2(i, j) + 0.5) / float(k)) / float(size);
            sum += sample_equirect(cube_direction(id.z, st));
        }
    }
    vec4 radiance = vec4(sum / float(k * k), 1.0);
    imageStore(u_environment, ivec3(id), radiance);
    imageStore(u_mirror, ivec3(id), radiance);
}
