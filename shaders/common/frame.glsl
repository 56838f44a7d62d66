// GlobalUBO: per-frame data at set 0, binding 0. Mirrors himalaya/graph/frame_data.py.
#ifndef HIMALAYA_FRAME_GLSL
#define HIMALAYA_FRAME_GLSL

layout(set = 0, binding = 0, std140) uniform GlobalUBO {
    mat4 view;
    mat4 proj;
    mat4 view_proj;
    mat4 inv_view;
    mat4 inv_proj;
    vec4 camera_position;
    uvec2 viewport;
    uint frame;
    // Frames of valid history behind this one; 0 on the first frame after a reset/resize.
    uint history_frames;
    float time;
    float delta_time;
} g_frame;

#endif
