#version 460
// Conservative coverage of the lightmap pages: every texel whose square a lightmapped
// triangle touches (in page-texel space) keeps the key of the triangle that holds its
// centre, or else of the nearest one (lightmap.glsl). Conservative, so thin charts that
// miss every texel centre still get texels. Mode 0 clears the coverage, mode 1 draws:
// one workgroup per triangle, its invocations walking the triangle's texel bounds.
#extension GL_EXT_nonuniform_qualifier : require
#include "rt_scene.glsl"
#include "scene.glsl"
#include "lightmap.glsl"

layout(local_size_x = 64) in;
#ifdef LM_ARRAY
layout(set = 2, binding = 0, r32ui) uniform uimage2DArray u_coverage;
#else
layout(set = 2, binding = 0, r32ui) uniform uimage2D u_coverage;
#endif

layout(push_constant) uniform Push {
    uint64_t vertices;
    uint64_t indices;
    uint64_t table;
    uint rows;
    uint triangles;
    uint page_size;
    uint mode;
} pc;

const uint GROUPS_X = 65535u;

// Separating-axis test of the triangle against the square [x, x+1] x [y, y+1] along
// the normal of one edge (the bounds already overlap on the x and y axes).
bool overlaps_along(vec2 axis, vec2 p[3], vec2 lo) {
    float t0 = dot(p[0], axis), t1 = dot(p[1], axis), t2 = dot(p[2], axis);
    float c0 = dot(lo, axis), cx = dot(lo + vec2(1, 0), axis);
    float cy = dot(lo + vec2(0, 1), axis), cxy = dot(lo + vec2(1, 1), axis);
    float tmin = min(t0, min(t1, t2)), tmax = max(t0, max(t1, t2));
    float smin = min(min(c0, cx), min(cy, cxy)), smax = max(max(c0, cx), max(cy, cxy));
    const float eps = 1e-6;  // touching along a line is not coverage
    return tmax > smin + eps && smax > tmin + eps;
}

void clear_coverage() {
    uint lid = gl_LocalInvocationID.x;
    ivec2 p = ivec2(gl_WorkGroupID.xy * 8u + uvec2(lid % 8u, lid / 8u));
    if (any(greaterThanEqual(p, ivec2(pc.page_size)))) return;
    imageStore(u_coverage, LM_TEXEL(p, int(gl_WorkGroupID.z)), uvec4(0u));
}

void main() {
    if (pc.mode == 0u) {
        clear_coverage();
        return;
    }
    uint t = gl_WorkGroupID.y * GROUPS_X + gl_WorkGroupID.x;
    if (t >= pc.triangles) return;
    LightmapDraws table = LightmapDraws(pc.table);
    LightmapDraw row = table.rows[lm_find_row(table, pc.rows, t)];
    LmTriangle tri = lm_triangle(RtVertices(pc.vertices), RtIndices(pc.indices), row, t,
                                 float(pc.page_size));
    // a triangle with no area in the atlas (xatlas puts degenerate faces at one point)
    // owns no texel
    if (abs(lm_cross(tri.p[1] - tri.p[0], tri.p[2] - tri.p[0])) < 1e-8) return;
    vec2 lo = min(tri.p[0], min(tri.p[1], tri.p[2]));
    vec2 hi = max(tri.p[0], max(tri.p[1], tri.p[2]));
    ivec2 first = clamp(ivec2(floor(lo)), ivec2(0), ivec2(pc.page_size - 1u));
    ivec2 last = clamp(ivec2(floor(hi)), ivec2(0), ivec2(pc.page_size - 1u));
    ivec2 span = last - first + 1;
    vec2 normals[3];
    for (int i = 0; i < 3; ++i) {
        vec2 e = tri.p[(i + 1) % 3] - tri.p[i];
        normals[i] = vec2(-e.y, e.x);
    }
    for (int i = int(gl_LocalInvocationID.x); i < span.x * span.y; i += 64) {
        ivec2 texel = first + ivec2(i % span.x, i / span.x);
        vec2 corner = vec2(texel);
        const float eps = 1e-6;
        if (!(hi.x > corner.x + eps && lo.x < corner.x + 1.0 - eps && hi.y > corner.y + eps
              && lo.y < corner.y + 1.0 - eps)) continue;
        if (!(overlaps_along(normals[0], tri.p, corner) && overlaps_along(normals[1], tri.p, corner)
              && overlaps_along(normals[2], tri.p, corner))) continue;
        vec2 centre = corner + 0.5;
        bool inside;
        vec2 nearest = lm_closest_point(tri.p, centre, inside);
        uint key = lm_key(inside, distance(nearest, centre), t);
        imageAtomicMax(u_coverage, LM_TEXEL(texel, int(tri.page)), key);
    }
}
