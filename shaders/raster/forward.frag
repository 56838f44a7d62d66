#version 460
// Forward lighting: the sun with cascaded shadows, punctual lights, split-sum IBL (or,
// with BAKED_LIGHT, the bake's lightmaps and reflection probes: baked_light.glsl),
// emissive; HDR radiance out. Runs after the prepass with depth test EQUAL, so each
// sample is shaded once.
#extension GL_EXT_nonuniform_qualifier : require
#include "lighting.glsl"
#include "facing.glsl"

#ifndef NO_SHADOWS
layout(set = 2, binding = 0) uniform sampler2DArrayShadow u_shadow_map;
#define CASCADES_BINDING 2  // the slot 'cascades' (after shadow_map and light_grid)
#include "shadows.glsl"
#endif

#ifdef LIGHT_GRID
// Forward+: the lights of this pixel's 16x16 tile (light_cull.comp)
layout(set = 2, binding = 1, std430) readonly buffer Grid { uint data[]; } u_grid;
#define TILE 16
#define MAX_TILE_LIGHTS 63
#endif

layout(location = 0) centroid in vec3 v_world;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec2 v_uv0;
layout(location = 4) in vec2 v_uv1;
layout(location = 5) in vec4 v_color;
layout(location = 6) flat in uint v_material;
#ifdef BAKED_LIGHT
layout(location = 7) flat in uint v_draw;
#include "baked_light.glsl"
#endif

#ifdef AMBIENT_OCCLUSION
// GTAO after its filters: bent normal (world) and visibility, one texel per pixel
layout(set = 2, binding = AO_BINDING) uniform sampler2D u_ao;
#endif
#ifdef CONTACT_SHADOWS
// the sun's contact-shadow visibility per pixel (contact_shadows.comp)
layout(set = 2, binding = CONTACT_BINDING) uniform sampler2D u_contact;
#endif

layout(location = 0) out vec4 o_color;

void main() {
#ifdef ALPHA_MASK_TEST
    if (alpha_rejected(v_material, v_uv0, v_uv1, v_color)) discard;
#endif
    Surface s = evaluate_material(v_material, v_normal, v_tangent, v_uv0, v_uv1, v_color,
                                  gltf_front_facing());
    vec3 V = safe_normalize(g_frame.camera_position.xyz - v_world, s.normal);
    float NoV = max(dot(s.normal, V), MIN_N_DOT_V);
    vec2 dfg = brdf_lut(NoV, s.roughness);
    vec3 compensation = energy_compensation(specular_f0(s.base_color, s.metallic), dfg);

    vec3 color = s.emissive;
    if (g_frame.sun_direction.w > 0.0) {
        vec3 L = -g_frame.sun_direction.xyz;
        float visibility = 1.0;
#ifndef NO_SHADOWS
        float depth = -(g_frame.view * vec4(v_world, 1.0)).z;
        vec3 geometric = safe_normalize(gltf_front_facing() ? v_normal : -v_normal);
        visibility = sun_visibility(v_world, geometric, depth);
#endif
#ifdef CONTACT_SHADOWS
        visibility *= texelFetch(u_contact, ivec2(gl_FragCoord.xy), 0).r;
#endif
        color += shade(s, V, L, g_frame.sun_radiance.rgb, compensation) * visibility;
    }
#ifdef LIGHT_GRID
    uint tiles_x = (g_frame.viewport.x + TILE - 1u) / TILE;
    uvec2 tile = uvec2(gl_FragCoord.xy) / TILE;
    uint base = (tile.y * tiles_x + tile.x) * (MAX_TILE_LIGHTS + 1u);
    uint count = u_grid.data[base];
    for (uint k = 0u; k < count; ++k) {
        color += punctual_light(s, v_world, V, compensation, u_grid.data[base + 1u + k]);
    }
#else
    color += punctual_lights(s, v_world, V, compensation);
#endif
    AmbientOcclusion ao = no_ambient_occlusion(s.normal);
#ifdef AMBIENT_OCCLUSION
    vec4 a = texelFetch(u_ao, ivec2(gl_FragCoord.xy), 0);
    ao.visibility = a.w;
    // the bent normal of the pixel's resolved surface; this sample's own normal where
    // the two disagree (a sample across an edge from the pixel's surface)
    if (dot(a.xyz, s.normal) > 0.0) ao.bent = a.xyz;
#endif
#ifdef BAKED_LIGHT
    color += baked_light(s, v_world, V, dfg, compensation, v_draw, v_uv1, v_normal, ao);
#else
    color += image_based_light(s, V, dfg, compensation, ao);
#endif
#ifdef TRANSPARENT
    o_color = vec4(color, s.alpha);
#else
    o_color = vec4(color, 1.0);
#endif
}
