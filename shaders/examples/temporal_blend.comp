#version 460
// Exponential moving average over frames: out = mix(history, current, alpha), or with
// `cumulative` the running mean since the last accumulation reset. Without a valid
// history (first frame, after a resize) the output is the current frame. It does not
// reproject: a moving camera smears it (the example renders a fixed pattern).
#include "frame.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_current;
layout(set = 2, binding = 1) uniform sampler2D u_history;
layout(set = 2, binding = 2, rgba16f) uniform writeonly image2D u_out;

#include "params/temporal_blend.glsl"

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_out);
    if (any(greaterThanEqual(p, size))) return;
    vec4 current = texelFetch(u_current, p, 0);
    // cumulative: alpha = 1/(n+1), a running mean over all frames since the reset
    bool cumulative = u_params.cumulative != 0u;
    uint n = cumulative ? g_frame.accumulated_frames : g_frame.history_valid_frames;
    float alpha = cumulative ? 1.0 / float(n + 1u) : u_params.alpha;
    vec4 result = current;
    if (n > 0u) {
        result = mix(texelFetch(u_history, p, 0), current, alpha);
    }
    imageStore(u_out, p, result);
}
