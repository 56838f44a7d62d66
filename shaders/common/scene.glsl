// The scene's GPU structs (std430) at set 0; mirrors himalaya/scene/gpu/layout.py.
// Includers enable GL_EXT_nonuniform_qualifier (bindless indexing) before any code.
#ifndef HIMALAYA_SCENE_GLSL
#define HIMALAYA_SCENE_GLSL

#include "set0.glsl"

#define SLOT_BASE_COLOR 0
#define SLOT_METALLIC_ROUGHNESS 1
#define SLOT_NORMAL 2
#define SLOT_OCCLUSION 3
#define SLOT_EMISSIVE 4

#define ALPHA_OPAQUE 0u
#define ALPHA_MASK 1u
#define ALPHA_BLEND 2u

#include "punctual.glsl"

struct Material {
    vec4 base_color;
    vec4 emissive;
    float metallic;
    float roughness;
    float normal_scale;
    float occlusion_strength;
    float alpha_cutoff;
    uint alpha_mode;
    uint double_sided;
    uint texcoords;
    uint tex[8];
    vec4 uv_transform[10];
};

struct Instance {
    mat4 model;
    mat4 normal_matrix;
};

struct Draw {
    uint index_count;
    uint first_index;
    int vertex_offset;
    uint instance;
    uint material;
    uint bucket;
    uint pad0;
    uint pad1;
    vec4 sphere;
};

struct Light {
    vec4 position_range;
    vec4 direction_type;
    vec4 color_intensity;
    vec4 cone;
};

layout(set = 0, binding = SET0_LIGHTS, std430) readonly buffer LightBuffer { Light lights[]; };

// punctual_irradiance of one of the scene's lights
vec3 light_irradiance(Light l, vec3 P, out vec3 L, out float dist) {
    return punctual_irradiance(uint(l.direction_type.w), l.position_range.xyz,
                               l.position_range.w, l.direction_type.xyz, l.cone.xy,
                               l.color_intensity.rgb, P, L, dist);
}
layout(set = 0, binding = SET0_MATERIALS, std430) readonly buffer MaterialBuffer { Material materials[]; };
layout(set = 0, binding = SET0_INSTANCES, std430) readonly buffer InstanceBuffer { Instance instances[]; };
layout(set = 0, binding = SET0_DRAWS, std430) readonly buffer DrawBuffer { Draw draws[]; };

layout(set = 1, binding = 0) uniform sampler2D bindless_textures[];
layout(set = 1, binding = 1) uniform samplerCube bindless_cubemaps[];

vec2 material_uv(Material m, int slot, vec2 uv0, vec2 uv1) {
    vec2 uv = ((m.texcoords >> uint(slot)) & 1u) != 0u ? uv1 : uv0;
    vec4 r0 = m.uv_transform[2 * slot];
    vec4 r1 = m.uv_transform[2 * slot + 1];
    return vec2(dot(r0.xyz, vec3(uv, 1.0)), dot(r1.xyz, vec3(uv, 1.0)));
}

vec4 sample_material(Material m, int slot, vec2 uv0, vec2 uv1) {
#ifdef MATERIAL_LOD0
    // ray-tracing stages have no derivatives: the finest mip
    return textureLod(bindless_textures[nonuniformEXT(m.tex[slot])],
                      material_uv(m, slot, uv0, uv1), 0.0);
#else
    return texture(bindless_textures[nonuniformEXT(m.tex[slot])], material_uv(m, slot, uv0, uv1));
#endif
}

#endif
