#version 460
// What surface each pixel's centre sees, in the terms the path tracer's first-hit AOVs
// use (pt.rgen, SURFACE_AOV): ids, and the base colour and shading normal at the finest
// mip, as ray-tracing stages sample them (the prepass's normal is mip-filtered). Single-sampled, every alpha mode: MASK is alpha-tested like the
// prepass, BLEND is drawn opaque (the tracer hits it with probability alpha).
#extension GL_EXT_nonuniform_qualifier : require
#define MATERIAL_LOD0
#include "material.glsl"
#include "facing.glsl"

layout(location = 0) centroid in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec2 v_uv0;
layout(location = 4) in vec2 v_uv1;
layout(location = 5) in vec4 v_color;
layout(location = 6) flat in uint v_material;
layout(location = 7) flat in uint v_draw;

layout(location = 0) out uvec4 o_surface;
layout(location = 1) out vec4 o_albedo;  // a: the surface's alpha
layout(location = 2) out vec4 o_normal;

void main() {
#ifdef ALPHA_MASK_TEST
    if (alpha_rejected(v_material, v_uv0, v_uv1, v_color)) discard;
#endif
    Draw d = draws[v_draw];
    Surface s = evaluate_material(v_material, v_normal, v_tangent, v_uv0, v_uv1, v_color,
                                  gltf_front_facing());
    // gl_PrimitiveID counts the triangles of this draw, which is one mesh primitive
#ifdef NO_PRIMITIVE_ID
    uint triangle = 0xFFFFFFFFu;
#else
    uint triangle = uint(gl_PrimitiveID);
#endif
    o_surface = uvec4(d.instance + 1u, d.material, d.first_index, triangle);
    o_albedo = vec4(s.base_color, s.alpha);
    o_normal = vec4(s.normal, 1.0);
}
