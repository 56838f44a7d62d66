#version 460
// Copies every GlobalUBO field into a float buffer, in declaration order, so a test can
// compare the host dtype's offsets with what the shader reads.
#include "frame.glsl"

layout(local_size_x = 1) in;
layout(set = 2, binding = 0, std430) writeonly buffer Out { float v[]; } o;

void main() {
    int k = 0;
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = g_frame.view[c][r];
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = g_frame.proj[c][r];
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = g_frame.view_proj[c][r];
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = g_frame.inv_view[c][r];
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = g_frame.inv_proj[c][r];
    for (int i = 0; i < 4; ++i) o.v[k++] = g_frame.camera_position[i];
    o.v[k++] = float(g_frame.viewport.x);
    o.v[k++] = float(g_frame.viewport.y);
    o.v[k++] = float(g_frame.frame);
    o.v[k++] = float(g_frame.accumulated_frames);
    o.v[k++] = g_frame.time;
    o.v[k++] = g_frame.delta_time;
    o.v[k++] = g_frame.camera_near;
    o.v[k++] = g_frame.camera_far;
    for (int i = 0; i < 4; ++i) o.v[k++] = g_frame.sun_direction[i];
    for (int i = 0; i < 4; ++i) o.v[k++] = g_frame.sun_radiance[i];
    o.v[k++] = float(g_frame.light_count);
    o.v[k++] = float(g_frame.env_cubemap);
    o.v[k++] = float(g_frame.irradiance_cubemap);
    o.v[k++] = float(g_frame.prefiltered_cubemap);
    o.v[k++] = float(g_frame.brdf_lut);
    o.v[k++] = g_frame.prefiltered_mips;
    o.v[k++] = g_frame.env_intensity;
    o.v[k++] = float(g_frame.flags);
    o.v[k++] = g_frame.exposure;
    o.v[k++] = float(g_frame.sun_light);
    o.v[k++] = float(g_frame.history_valid_frames);
    o.v[k++] = float(g_frame.iteration);
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = g_frame.prev_view_proj[c][r];
    for (int i = 0; i < 4; ++i) o.v[k++] = g_frame.jitter[i];
}
