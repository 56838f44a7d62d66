#version 460
// Edge-preserving bilateral filter of the AO image (and its upsampling from half
// resolution): taps weighted by a Gaussian in screen distance, by the distance of their
// surface from this pixel's tangent plane and by the angle between the normals.
#include "view_depth.glsl"
#include "brdf.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_ao;
layout(set = 2, binding = 1) uniform sampler2D u_depth;   // the pyramid; mip 0 is used
layout(set = 2, binding = 2) uniform sampler2D u_normal;
layout(set = 2, binding = 3, rgba16f) uniform writeonly image2D u_out;
#include "params/ao_filter.glsl"

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 full = imageSize(u_out);
    if (any(greaterThanEqual(p, full))) return;
    ivec2 depth_size = textureSize(u_depth, 0);
    float depth = texelFetch(u_depth, min(p, depth_size - 1), 0).r;
    vec3 n = texelFetch(u_normal, p, 0).xyz;
    if (depth >= BACKGROUND_DEPTH || dot(n, n) < 1e-8) {
        imageStore(u_out, p, vec4(0.0, 0.0, 0.0, 1.0));
        return;
    }
    n = normalize(n);
    vec3 n_view = mat3(g_frame.view) * n;
    vec2 uv = (vec2(p) + 0.5) / vec2(full);
    vec3 P = view_position_uv(uv, depth);
    ivec2 ao_size = textureSize(u_ao, 0);
    // this pixel's place on the AO grid, and the full-resolution texel each AO texel stands
    // for (as gtao.comp picks it)
    vec2 c = (vec2(p) + 0.5) * vec2(ao_size) / vec2(full) - 0.5;
    ivec2 centre = clamp(ivec2(round(c)), ivec2(0), ao_size - 1);
    int r = u_params.radius;
    float sigma_s = max(0.5 * float(r), 0.5);
    float plane_scale = 1.0 / (u_params.depth_sigma * depth);
    vec4 sum = vec4(0.0);
    float weight = 0.0;
    for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
            ivec2 q = centre + ivec2(dx, dy);
            if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, ao_size))) continue;
            ivec2 src = min(q * full / ao_size, full - 1);
            float dq = texelFetch(u_depth, min(src, depth_size - 1), 0).r;
            vec3 nq = texelFetch(u_normal, src, 0).xyz;
            if (dq >= BACKGROUND_DEPTH || dot(nq, nq) < 1e-8) continue;
            vec3 Q = view_position_uv((vec2(src) + 0.5) / vec2(full), dq);
            vec2 e = vec2(q) - c;
            float w = exp(-dot(e, e) / (2.0 * sigma_s * sigma_s));
            w *= exp(-abs(dot(n_view, Q - P)) * plane_scale);
            w *= pow(saturate(dot(n, normalize(nq))), u_params.normal_power);
            vec4 a = texelFetch(u_ao, q, 0);
            sum += w * a;
            weight += w;
        }
    }
    vec4 result = weight > 1e-6 ? sum / weight : texelFetch(u_ao, centre, 0);
    imageStore(u_out, p, vec4(safe_normalize(result.xyz, n), saturate(result.w)));
}
