#version 460
// Depth and the shading normal (normal map applied) of every opaque or masked surface.
#extension GL_EXT_nonuniform_qualifier : require
#include "material.glsl"
#include "facing.glsl"

layout(location = 0) centroid in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec2 v_uv0;
layout(location = 4) in vec2 v_uv1;
layout(location = 5) in vec4 v_color;
layout(location = 6) flat in uint v_material;

layout(location = 0) out vec4 o_normal;

void main() {
#ifdef ALPHA_MASK_TEST
    if (alpha_rejected(v_material, v_uv0, v_uv1, v_color)) discard;
#endif
    Surface s = evaluate_material(v_material, v_normal, v_tangent, v_uv0, v_uv1, v_color,
                                  gltf_front_facing());
    o_normal = vec4(s.normal, 1.0);
}
