#version 460
// Forward+ light culling: for every 16x16 pixel tile, the point and spot lights whose
// range reaches the tile's depth range. One workgroup per tile.
// Output per tile: uint count, then up to MAX_TILE_LIGHTS light indices.
#extension GL_EXT_nonuniform_qualifier : require
#include "frame.glsl"
#include "scene.glsl"

#define TILE 16
#define MAX_TILE_LIGHTS 63
layout(local_size_x = TILE, local_size_y = TILE) in;

// the multisampled depth: the tile's range must hold every sample a fragment may shade
#if SAMPLES > 1
layout(set = 2, binding = 0) uniform sampler2DMS u_depth;
#else
layout(set = 2, binding = 0) uniform sampler2D u_depth;
#endif
layout(set = 2, binding = 1, std430) writeonly buffer Grid { uint data[]; } grid;

shared uint s_min_depth;  // float bits: positive floats order like uints
shared uint s_max_depth;
shared uint s_count;
shared uint s_lights[MAX_TILE_LIGHTS];

// View-space position of a pixel at a reverse-Z depth.
vec3 view_position(vec2 pixel, float depth) {
    vec2 ndc = pixel / vec2(g_frame.viewport) * 2.0 - 1.0;
    vec4 v = g_frame.inv_proj * vec4(ndc, depth, 1.0);
    return v.xyz / v.w;
}

void main() {
    uint local = gl_LocalInvocationIndex;
    if (local == 0u) {
        s_min_depth = floatBitsToUint(1.0);
        s_max_depth = 0u;
        s_count = 0u;
    }
    barrier();
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = ivec2(g_frame.viewport);
    if (all(lessThan(p, size))) {
        for (int i = 0; i < SAMPLES; ++i) {
            float d = texelFetch(u_depth, p, i).r;
            if (d > 0.0) {  // background samples (the far plane) do not extend the range
                atomicMin(s_min_depth, floatBitsToUint(d));
                atomicMax(s_max_depth, floatBitsToUint(d));
            }
        }
    }
    barrier();
    uint tile_index = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    uint base = tile_index * (MAX_TILE_LIGHTS + 1u);
    bool empty = s_max_depth == 0u;
    if (!empty) {
        // the tile's view-space box: corners at the nearest and farthest depths
        float near_depth = uintBitsToFloat(s_max_depth);
        float far_depth = uintBitsToFloat(s_min_depth);
        vec2 lo = vec2(gl_WorkGroupID.xy * TILE);
        vec2 hi = min(lo + TILE, vec2(size));
        vec3 bmin = vec3(1e30), bmax = vec3(-1e30);
        for (int i = 0; i < 8; ++i) {
            vec2 px = vec2((i & 1) != 0 ? hi.x : lo.x, (i & 2) != 0 ? hi.y : lo.y);
            vec3 v = view_position(px, (i & 4) != 0 ? far_depth : near_depth);
            bmin = min(bmin, v);
            bmax = max(bmax, v);
        }
        for (uint i = local; i < g_frame.light_count; i += TILE * TILE) {
            if (i + 1u == g_frame.sun_light) continue;
            Light l = lights[i];
            float range = l.position_range.w;
            bool reach = true;
            if (uint(l.direction_type.w) != LIGHT_DIRECTIONAL && range > 0.0) {
                vec3 c = (g_frame.view * vec4(l.position_range.xyz, 1.0)).xyz;
                vec3 q = clamp(c, bmin, bmax);
                reach = dot(q - c, q - c) <= range * range;
            }
            if (reach) {
                uint slot = atomicAdd(s_count, 1u);
                if (slot < MAX_TILE_LIGHTS) s_lights[slot] = i;
            }
        }
    }
    barrier();
    uint count = empty ? 0u : min(s_count, uint(MAX_TILE_LIGHTS));
    if (local == 0u) grid.data[base] = count;
    for (uint i = local; i < count; i += TILE * TILE) grid.data[base + 1u + i] = s_lights[i];
}
