#version 460
#extension GL_EXT_nonuniform_qualifier : require
// Frustum culling of every draw against one or more views; visible draws become
// VkDrawIndexedIndirectCommands, appended to the range of their pipeline bucket.
// Layout of the output buffer, per view: uint counts[16]; then one command per draw.
#include "frame.glsl"
#include "scene.glsl"

#define BUCKETS 9
layout(local_size_x = 64) in;

struct Command {
    uint index_count;
    uint instance_count;
    uint first_index;
    int vertex_offset;
    uint first_instance;
};

layout(set = 2, binding = 0, std430) buffer Commands { uint data[]; } out_buf;

layout(push_constant) uniform Push {
    uint draw_count;
    uint view_base;     // 0: the camera; 1 + i: cascade i (the dispatch's z adds to it)
    uint view_stride;   // uints between the regions of two views
    uint clear;         // 1: this dispatch only zeroes the counts
    uint bucket_first[BUCKETS];  // draws are sorted by bucket: where each bucket starts
} pc;

#ifdef SHADOW_VIEWS
#define CASCADES_BINDING 1  // shadow_cull's slot 'cascades'
#include "shadow_cascades.glsl"
#endif

mat4 view_matrix(uint view) {
#ifdef SHADOW_VIEWS
    if (view > 0u) return u_cascades.view_proj[view - 1u];
#endif
    return g_frame.view_proj;
}

// Gribb-Hartmann planes of a reverse-Z projection: left, right, top, bottom, near, far.
// The far plane of an infinite projection is degenerate (all zero) and always passes.
bool sphere_visible(mat4 m, vec4 sphere) {
    vec4 r0 = vec4(m[0][0], m[1][0], m[2][0], m[3][0]);
    vec4 r1 = vec4(m[0][1], m[1][1], m[2][1], m[3][1]);
    vec4 r2 = vec4(m[0][2], m[1][2], m[2][2], m[3][2]);
    vec4 r3 = vec4(m[0][3], m[1][3], m[2][3], m[3][3]);
    vec4 planes[6] = vec4[](r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 - r2, r2);
    for (int i = 0; i < 6; ++i) {
        float len = length(planes[i].xyz);
        if (len < 1e-20) continue;
        if (dot(planes[i].xyz, sphere.xyz) + planes[i].w < -sphere.w * len) return false;
    }
    return true;
}

void main() {
    uint view = pc.view_base + gl_WorkGroupID.z;
    uint base = gl_WorkGroupID.z * pc.view_stride;
    uint i = gl_GlobalInvocationID.x;
    if (pc.clear != 0u) {
        if (i < 16u) out_buf.data[base + i] = 0u;
        return;
    }
    if (i >= pc.draw_count) return;
    Draw d = draws[i];
    if (!sphere_visible(view_matrix(view), d.sphere)) return;
    uint slot = atomicAdd(out_buf.data[base + d.bucket], 1u);
    uint at = base + 16u + 5u * (pc.bucket_first[d.bucket] + slot);
    out_buf.data[at + 0u] = d.index_count;
    out_buf.data[at + 1u] = 1u;
    out_buf.data[at + 2u] = d.first_index;
    out_buf.data[at + 3u] = uint(d.vertex_offset);
    out_buf.data[at + 4u] = i;
}
