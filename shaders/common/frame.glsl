// GlobalUBO: per-frame data at set 0, binding 0. Mirrors himalaya/graph/frame_data.py.
#ifndef HIMALAYA_FRAME_GLSL
#define HIMALAYA_FRAME_GLSL

#include "set0.glsl"

layout(set = 0, binding = SET0_FRAME, std140) uniform GlobalUBO {
    mat4 view;
    mat4 proj;
    mat4 view_proj;
    mat4 inv_view;
    mat4 inv_proj;
    vec4 camera_position;
    uvec2 viewport;
    uint frame;
    // Frames accumulated since the last accumulation reset (the camera moved, a parameter
    // changed): what accumulating passes (the path tracer) average over.
    uint accumulated_frames;
    float time;
    float delta_time;
    float camera_near;
    float camera_far;  // 0: infinite reverse-Z projection
    vec4 sun_direction;  // xyz: direction the light travels; w: 1 when there is a sun
    vec4 sun_radiance;   // rgb: illuminance (lux) times colour
    uint light_count;
    uint env_cubemap;
    uint irradiance_cubemap;
    uint prefiltered_cubemap;
    uint brdf_lut;
    float prefiltered_mips;
    float env_intensity;
    uint flags;
    float exposure;  // scene radiance to display: 1 / (1.2 * 2^EV100)
    uint sun_light;  // index + 1 of the sun in the light buffer (lit with shadows); 0: none
    // Frames of valid history behind this one: 0 after a build, a resize or an explicit
    // invalidation, but not when the camera moves (temporal filters reproject).
    uint history_valid_frames;
    uint iteration;  // a job's iteration index (a tile, a probe, a sample); 0 outside jobs
    mat4 prev_view_proj;  // the previous frame's view_proj
    // xy: the sub-pixel offset of this frame in pixels (Halton 2, 3, in [-0.5, 0.5)),
    // zw: the same in NDC; zero unless the pipeline's settings ask for jitter
    vec4 jitter;
} g_frame;

#endif
