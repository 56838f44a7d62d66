#version 460
// Contact shadows: from each pixel's surface (lifted off it by a tenth of a pixel's
// footprint along the normal), a few steps toward the sun through the depth buffer; a
// step behind the depth buffer's surface (by more than that surface's uncertainty there,
// and less than the thickness) is shadowed. The surface under a step is interpolated
// from the texel centres as GTAO's samples are (pyramid_taps.glsl: exact for planes), so
// a sloped floor does not shadow itself. A fixed per-pixel dither spreads the steps (no
// temporal filter follows).
#include "view_depth.glsl"
#include "pyramid_taps.glsl"
#include "brdf.glsl"
#include "screen_noise.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_depth;   // the pyramid; mip 0 is used
layout(set = 2, binding = 1) uniform sampler2D u_normal;
layout(set = 2, binding = 2, r8) uniform writeonly image2D u_shadow;
#include "params/contact_shadows.glsl"

// the depth buffer's surface at uv (x), and how far the four texels around it spread in
// depth (y: where the surface is steep on screen or has an edge there, how uncertain x
// is), or a negative x outside the texel centres
vec2 surface_depth(vec2 uv) {
    PyramidTaps taps;
    if (!pyramid_taps(u_depth, uv, 0, taps)) return vec2(-1.0, 0.0);
    vec4 i = taps.inverse;
    float nearest = max(max(i.x, i.y), max(i.z, i.w));  // of inverse depths, the largest
    float farthest = min(min(i.x, i.y), min(i.z, i.w));
    float spread = min(1.0 / max(farthest, 1e-30), BACKGROUND_DEPTH) - 1.0 / nearest;
    return vec2(tapped_depth(taps), spread);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_shadow);
    if (any(greaterThanEqual(p, size))) return;
    float depth = texelFetch(u_depth, p, 0).r;
    vec3 n = texelFetch(u_normal, p, 0).xyz;
    vec3 L = mat3(g_frame.view) * -g_frame.sun_direction.xyz;
    vec3 n_view = mat3(g_frame.view) * n;
    if (depth >= BACKGROUND_DEPTH || dot(n, n) < 1e-8 || g_frame.sun_direction.w <= 0.0
        || dot(n_view, L) <= 0.0) {
        imageStore(u_shadow, p, vec4(1.0));  // nothing to shadow, or the sun's own back
        return;
    }
    L = normalize(L);
    n_view = normalize(n_view);
    vec2 uv = (vec2(p) + 0.5) / vec2(size);
    vec3 P = view_position_uv(uv, depth);
    float footprint = 1.0 / pixels_per_metre(depth, float(size.y));
    vec3 origin = P + n_view * (0.1 * footprint);
    // the march's length on screen is bounded (close to the camera a metre is many pixels)
    float length_m = min(u_params.ray_length,
                         u_params.max_screen_length * float(size.y) * footprint);
    int steps = max(u_params.steps, 1);
    float jitter = screen_noise(p, 0u).x;
    float visibility = 1.0;
    for (int i = 0; i < steps; ++i) {
        float t = (float(i) + jitter) / float(steps) * length_m;
        vec3 R = origin + L * t;
        if (R.z >= 0.0 && !is_orthographic()) break;  // behind the camera
        vec4 clip = g_frame.proj * vec4(R, 1.0);
        vec2 scene = surface_depth(clip.xy / clip.w * 0.5 + 0.5);
        if (scene.x < 0.0) break;  // off screen
        float behind = -R.z - scene.x;
        // behind by more than the surface's own uncertainty there: a quarter of the depth
        // spread of the texels around (a steep or curved surface, the nearest sample that
        // the resolved depth keeps) and a tenth of a pixel
        float margin = 0.25 * scene.y + 0.1 / pixels_per_metre(-R.z, float(size.y));
        if (behind > margin && behind < u_params.thickness) {
            visibility = 0.0;
            break;
        }
    }
    imageStore(u_shadow, p, vec4(visibility));
}
