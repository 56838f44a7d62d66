// View-space positions from the depth pyramid's linear depth, for any projection the
// camera module makes (perspective or orthographic, reverse-Z, finite or infinite, with
// or without a sub-pixel jitter in proj[2].xy). View space: x right, y up, the camera
// looking down -z; "depth" is -z in metres.
#ifndef HIMALAYA_VIEW_DEPTH_GLSL
#define HIMALAYA_VIEW_DEPTH_GLSL

#include "frame.glsl"

// himalaya.passes.screen.depth_pyramid.BACKGROUND_DEPTH
const float BACKGROUND_DEPTH = 1.0e8;

bool is_orthographic() { return g_frame.proj[2][3] == 0.0; }

// clip.w of a point at this depth: the depth itself (perspective) or 1 (orthographic)
float clip_w(float depth) { return g_frame.proj[3][3] - g_frame.proj[2][3] * depth; }

// the view-space point at normalized device xy `ndc` and view depth `depth`
vec3 view_position(vec2 ndc, float depth) {
    float w = clip_w(depth);
    vec2 xy = (ndc * w + vec2(g_frame.proj[2][0], g_frame.proj[2][1]) * depth
               - vec2(g_frame.proj[3][0], g_frame.proj[3][1]))
            / vec2(g_frame.proj[0][0], g_frame.proj[1][1]);
    return vec3(xy, -depth);
}

// the same from a texture coordinate in [0, 1]^2 (y down, as NDC's y)
vec3 view_position_uv(vec2 uv, float depth) { return view_position(uv * 2.0 - 1.0, depth); }

// the view depth of a reverse-Z NDC depth (0: no geometry)
float linear_depth(vec2 ndc, float z) {
    if (z <= 0.0) return BACKGROUND_DEPTH;
    vec4 v = g_frame.inv_proj * vec4(ndc, z, 1.0);
    return min(-v.z / v.w, BACKGROUND_DEPTH);
}

// how many pixels of a viewport `height` pixels high a metre spans at this depth
float pixels_per_metre(float depth, float height) {
    return 0.5 * height * abs(g_frame.proj[1][1]) / clip_w(depth);
}

// the direction from a view-space point toward the camera
vec3 view_direction(vec3 P) {
    return is_orthographic() ? vec3(0.0, 0.0, 1.0) : normalize(-P);
}

#endif
