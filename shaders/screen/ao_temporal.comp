#version 460
// Temporal accumulation of the AO: reprojection by the previous view-projection,
// disocclusion rejection by depth and normal per bilinear tap, neighbourhood clamping of
// the history, and a per-pixel history length (meta.y) that sets the blend weight.
#include "view_depth.glsl"
#include "brdf.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_current;
layout(set = 2, binding = 1) uniform sampler2D u_history;
layout(set = 2, binding = 2) uniform sampler2D u_meta_history;
layout(set = 2, binding = 3) uniform sampler2D u_depth;   // the pyramid; mip 0 is used
layout(set = 2, binding = 4) uniform sampler2D u_normal;
layout(set = 2, binding = 5, rgba16f) uniform writeonly image2D u_out;
layout(set = 2, binding = 6, rgba16f) uniform writeonly image2D u_meta;
#include "params/ao_temporal.glsl"

const float META_MAX_DEPTH = 65000.0;  // what half floats hold

// +-1 by the sign of each component, zero counting as positive
vec2 sign_not_zero(vec2 v) { return vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0); }

vec2 oct_encode(vec3 n) {
    n /= abs(n.x) + abs(n.y) + abs(n.z);
    return n.z < 0.0 ? (1.0 - abs(n.yx)) * sign_not_zero(n.xy) : n.xy;
}

vec3 oct_decode(vec2 e) {
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) n.xy = (1.0 - abs(n.yx)) * sign_not_zero(n.xy);
    return safe_normalize(n);
}

// the view depth of a point in the previous frame, from its clip position there (the
// projection taken to be this frame's)
float previous_depth(vec4 clip) {
    if (!is_orthographic()) return clip.w;
    return -(clip.z - g_frame.proj[3][2]) / g_frame.proj[2][2];
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_out);
    if (any(greaterThanEqual(p, size))) return;
    float depth = texelFetch(u_depth, p, 0).r;
    vec3 n = texelFetch(u_normal, p, 0).xyz;
    vec4 current = texelFetch(u_current, p, 0);
    if (depth >= BACKGROUND_DEPTH || dot(n, n) < 1e-8) {
        imageStore(u_out, p, vec4(0.0, 0.0, 0.0, 1.0));
        imageStore(u_meta, p, vec4(META_MAX_DEPTH, 0.0, 0.0, 0.0));
        return;
    }
    n = normalize(n);
    vec2 uv = (vec2(p) + 0.5) / vec2(size);
    vec3 world = (g_frame.inv_view * vec4(view_position_uv(uv, depth), 1.0)).xyz;

    vec4 history = vec4(0.0);
    float length_sum = 0.0;
    float weight = 0.0;
    vec4 clip = g_frame.prev_view_proj * vec4(world, 1.0);
    if (g_frame.history_valid_frames > 0u && clip.w > 0.0) {
        float expected = previous_depth(clip);
        vec2 texel = (clip.xy / clip.w * 0.5 + 0.5) * vec2(size) - 0.5;
        ivec2 base = ivec2(floor(texel));
        vec2 f = texel - vec2(base);
        for (int i = 0; i < 4; ++i) {
            ivec2 o = ivec2(i & 1, i >> 1);
            ivec2 q = base + o;
            if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
            vec4 meta = texelFetch(u_meta_history, q, 0);
            if (meta.y < 1.0) continue;  // no history there
            if (abs(meta.x - expected) > u_params.depth_tolerance * expected) continue;
            if (dot(oct_decode(meta.zw), n) < u_params.normal_tolerance) continue;
            float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
            history += w * texelFetch(u_history, q, 0);
            length_sum += w * meta.y;
            weight += w;
        }
    }
    float frames = 0.0;
    if (weight > 1e-3) {
        history /= weight;
        frames = length_sum / weight;
        // the neighbourhood's range of this frame's visibility bounds the history's
        float lo = current.w, hi = current.w;
        for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
                ivec2 q = clamp(p + ivec2(dx, dy), ivec2(0), size - 1);
                float v = texelFetch(u_current, q, 0).w;
                lo = min(lo, v);
                hi = max(hi, v);
            }
        }
        history.w = clamp(history.w, lo - u_params.clamp_margin, hi + u_params.clamp_margin);
    }
    frames = min(frames + 1.0, float(u_params.max_history));
    float alpha = 1.0 / frames;
    vec4 blended = weight > 1e-3 ? mix(history, current, alpha) : current;
    vec3 bent = safe_normalize(blended.xyz, safe_normalize(current.xyz, n));
    imageStore(u_out, p, vec4(bent, saturate(blended.w)));
    imageStore(u_meta, p, vec4(min(depth, META_MAX_DEPTH), frames, oct_encode(n)));
}
