#version 460
// Vertex stage of every mesh pass (prepass, forward, shadows): one indirect draw per
// bucket; firstInstance of each command is the index of its Draw record.
#extension GL_EXT_nonuniform_qualifier : require
#include "frame.glsl"
#include "scene.glsl"

layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_tangent;
layout(location = 3) in vec2 a_uv0;
layout(location = 4) in vec2 a_uv1;
layout(location = 5) in vec4 a_color;

// centroid: with MSAA, a partly covered pixel is shaded at a point on its primitive
layout(location = 0) centroid out vec3 v_world;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec4 v_tangent;
layout(location = 3) out vec2 v_uv0;
layout(location = 4) out vec2 v_uv1;
layout(location = 5) out vec4 v_color;
layout(location = 6) flat out uint v_material;
#if defined(SURFACE_IDS) || defined(BAKED_LIGHT)
layout(location = 7) flat out uint v_draw;  // the Draw record (its baked light's row)
#endif
layout(location = 8) flat out uint v_mirrored;  // facing.glsl

#ifdef SHADOW
layout(push_constant) uniform Push { uint cascade; } pc;
#define CASCADES_BINDING 0  // csm_shadow's host_uniform slot 'cascades'
#include "shadow_cascades.glsl"
#endif

// The prepass and the forward pass must produce bit-identical depth (EQUAL test).
invariant gl_Position;

void main() {
    Draw d = draws[gl_InstanceIndex];
    Instance inst = instances[d.instance];
    vec4 world = inst.model * vec4(a_position, 1.0);
    v_world = world.xyz;
    v_normal = mat3(inst.normal_matrix) * a_normal;
    v_tangent = vec4(mat3(inst.model) * a_tangent.xyz, a_tangent.w);
    v_uv0 = a_uv0;
    v_uv1 = a_uv1;
    v_color = a_color;
    v_material = d.material;
    v_mirrored = determinant(mat3(inst.model)) < 0.0 ? 1u : 0u;
#if defined(SURFACE_IDS) || defined(BAKED_LIGHT)
    v_draw = gl_InstanceIndex;
#endif
#ifdef SHADOW
    gl_Position = u_cascades.view_proj[pc.cascade] * world;
#else
    gl_Position = g_frame.view_proj * world;
#endif
}
