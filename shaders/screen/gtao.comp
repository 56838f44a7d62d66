#version 460
// GTAO: horizon search in a few slices per pixel on the depth pyramid, the closed-form
// cosine-weighted visibility and bent normal of each (ambient_occlusion.glsl). Out:
// world-space bent normal and visibility; background pixels (0, 0, 0, 1).
#include "view_depth.glsl"
#include "pyramid_taps.glsl"
#include "ambient_occlusion.glsl"
#include "screen_noise.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_depth;   // the pyramid, every mip
layout(set = 2, binding = 1) uniform sampler2D u_normal;  // world space; 0: background
layout(set = 2, binding = 2, rgba16f) uniform writeonly image2D u_ao;
#include "params/gtao.glsl"

// XeGTAO's offset: samples this many mips below log2 of their distance in pixels
const float MIP_OFFSET = 3.3;

// The surface point the pyramid holds at uv on a mip (pyramid_taps.glsl); false off the
// texel centres.
bool sample_point(vec2 uv, int mip, out vec3 S) {
    PyramidTaps taps;
    S = vec3(0.0);
    if (!pyramid_taps(u_depth, uv, mip, taps)) return false;
    S = view_position_uv(uv, tapped_depth(taps));
    return true;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_ao);
    if (any(greaterThanEqual(p, size))) return;
    ivec2 full = textureSize(u_depth, 0);
    // the full-resolution texel this one stands for (itself, or the first of its 2x2)
    ivec2 src = min(p * full / size, full - 1);
    float depth = texelFetch(u_depth, src, 0).r;
    vec3 n_world = texelFetch(u_normal, src, 0).xyz;
    if (depth >= BACKGROUND_DEPTH || dot(n_world, n_world) < 1e-8) {
        imageStore(u_ao, p, vec4(0.0, 0.0, 0.0, 1.0));
        return;
    }
    n_world = normalize(n_world);
    vec2 uv = (vec2(src) + 0.5) / vec2(full);
    vec3 P = view_position_uv(uv, depth);
    vec3 V = view_direction(P);
    vec3 N = safe_normalize(mat3(g_frame.view) * n_world, V);

    float radius = u_params.radius;
    float radius_px = min(radius * pixels_per_metre(depth, float(full.y)),
                          u_params.max_screen_radius * float(full.y));
    if (!(radius_px >= 1.0)) {  // nothing within a pixel (or a non-finite radius)
        imageStore(u_ao, p, vec4(n_world, 1.0));
        return;
    }
    int mips = textureQueryLevels(u_depth);
    vec2 noise = screen_noise(p, g_frame.frame);
    int slices = max(u_params.slices, 1);
    int steps = max(u_params.steps, 1);
    float fade = max(u_params.falloff * radius, 1e-6 * radius);
    float visible = 0.0, open = 0.0;
    vec3 bent = vec3(0.0);
    for (int i = 0; i < slices; ++i) {
        float phi = (float(i) + noise.x) * PI / float(slices);
        vec2 omega = vec2(cos(phi), sin(phi));  // on screen, y down
        // the view-space direction that moves along omega on screen (pixels may not be
        // square: each axis by its own scale)
        vec3 dir = vec3(omega.x / (g_frame.proj[0][0] * float(full.x)),
                        omega.y / (g_frame.proj[1][1] * float(full.y)), 0.0);
        vec3 axis = safe_normalize(dir - dot(dir, V) * V, vec3(1.0, 0.0, 0.0));
        vec3 plane = cross(axis, V);  // the slice's normal
        vec3 proj_n = N - plane * dot(N, plane);
        float len_n = length(proj_n);
        if (len_n < 1e-4) continue;
        float cos_n = clamp(dot(proj_n, V) / len_n, -1.0, 1.0);
        float n = clamp((dot(proj_n, axis) < 0.0 ? -1.0 : 1.0) * acos(cos_n),
                        -AO_HALF_PI, AO_HALF_PI);
        float low_plus = cos(n + AO_HALF_PI), low_minus = cos(n - AO_HALF_PI);
        float hc_plus = low_plus, hc_minus = low_minus;
        for (int j = 0; j < steps; ++j) {
            float t = (float(j) + noise.y) / float(steps);
            float offset = t * t * radius_px + 1.0;  // denser near the pixel, never itself
            vec2 step_uv = omega * offset / vec2(full);
            int mip = clamp(int(log2(offset) - MIP_OFFSET), 0, mips - 1);
            for (int side = 0; side < 2; ++side) {
                vec3 S;
                if (!sample_point(side == 0 ? uv + step_uv : uv - step_uv, mip, S)) continue;
                vec3 D = S - P;
                float dist = length(D);
                float low = side == 0 ? low_plus : low_minus;
                float shc = dist > 0.0 ? dot(D, V) / dist : low;
                // past the radius an occluder counts no more: fade it to the low horizon
                shc = mix(low, shc, saturate((radius - dist) / fade));
                float hc = side == 0 ? hc_plus : hc_minus;
                hc = shc > hc ? shc : mix(hc, shc, u_params.thickness);
                if (side == 0) hc_plus = max(hc, low_plus); else hc_minus = max(hc, low_minus);
            }
        }
        float h_plus = min(acos(clamp(hc_plus, -1.0, 1.0)), n + AO_HALF_PI);
        float h_minus = max(-acos(clamp(hc_minus, -1.0, 1.0)), n - AO_HALF_PI);
        visible += len_n * gtao_slice_visibility(h_minus, h_plus, n);
        open += len_n * gtao_slice_open(n);
        vec2 b = gtao_slice_bent(h_minus, h_plus, n);
        bent += len_n * (b.x * V + b.y * axis);
    }
    float visibility = open > 0.0 ? saturate(visible / open) : 1.0;
    vec3 bent_world = safe_normalize(mat3(g_frame.inv_view) * bent, n_world);
    imageStore(u_ao, p, vec4(bent_world, visibility));
}
