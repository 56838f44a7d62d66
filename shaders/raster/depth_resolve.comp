#version 460
// Single-sampled depth and normal for screen-space effects: of the samples on the nearest
// surface (reverse-Z: within 5 % of the largest value), the mean depth and the mean
// normal, renormalized. Over a plane, NDC depth is affine on screen and the samples'
// centroid is the pixel centre, so the mean is the plane's depth there: GTAO's horizons
// on a grazing floor stay on it. At a silhouette, the samples behind are left out, so
// depth and normal describe the one surface.
#include "brdf.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
#if SAMPLES > 1
layout(set = 2, binding = 0) uniform sampler2DMS u_depth_ms;
layout(set = 2, binding = 1) uniform sampler2DMS u_normal_ms;
#else
layout(set = 2, binding = 0) uniform sampler2D u_depth_ms;
layout(set = 2, binding = 1) uniform sampler2D u_normal_ms;
#endif
layout(set = 2, binding = 2, r32f) uniform writeonly image2D u_depth;
layout(set = 2, binding = 3, rgba16f) uniform writeonly image2D u_normal;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(p, imageSize(u_depth)))) return;
    float depth = 0.0;
    vec3 n = vec3(0.0);
#if SAMPLES > 1
    float nearest = 0.0;
    for (int i = 0; i < SAMPLES; ++i) nearest = max(nearest, texelFetch(u_depth_ms, p, i).r);
    float count = 0.0;
    for (int i = 0; i < SAMPLES; ++i) {
        float d = texelFetch(u_depth_ms, p, i).r;
        if (d >= 0.95 * nearest) {
            depth += d;
            n += texelFetch(u_normal_ms, p, i).xyz;
            count += 1.0;
        }
    }
    depth /= count;
#else
    depth = texelFetch(u_depth_ms, p, 0).r;
    n = texelFetch(u_normal_ms, p, 0).xyz;
#endif
    imageStore(u_depth, p, vec4(depth));
    // background pixels have no normal: store 0 rather than an arbitrary direction
    imageStore(u_normal, p, vec4(depth > 0.0 ? safe_normalize(n) : vec3(0.0), 1.0));
}
