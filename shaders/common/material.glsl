// A glTF material evaluated at a surface point: factors times textures times vertex
// colour, the normal map applied, everything guarded against degenerate inputs.
#ifndef HIMALAYA_MATERIAL_GLSL
#define HIMALAYA_MATERIAL_GLSL

#include "brdf.glsl"
#include "scene.glsl"

// bindless index of the default flat normal map (himalaya.rhi.bindless.FLAT_NORMAL)
#define TEXTURE_FLAT_NORMAL 2u

struct Surface {
    vec3 base_color;
    float alpha;
    float metallic;
    float roughness;  // perceptual
    float occlusion;
    vec3 emissive;
    vec3 normal;      // shading normal (normal map applied), unit
};

// Tangent-space normal from a normal-map texel: only x and y are trusted (BC5 stores
// two channels), z is rebuilt so the vector is unit length.
vec3 decode_normal_map(vec4 texel) {
    vec2 xy = texel.xy * 2.0 - 1.0;
    return vec3(xy, sqrt(max(0.0, 1.0 - dot(xy, xy))));
}

Surface evaluate_material(uint material_index, vec3 geometric_normal, vec4 tangent, vec2 uv0,
                          vec2 uv1, vec4 vertex_color, bool front_facing) {
    Material m = materials[material_index];
    Surface s;
    vec4 base = m.base_color * sample_material(m, SLOT_BASE_COLOR, uv0, uv1) * vertex_color;
    s.base_color = clamp(base.rgb, 0.0, 1.0);
    s.alpha = base.a;
    vec4 mr = sample_material(m, SLOT_METALLIC_ROUGHNESS, uv0, uv1);
    s.roughness = clamp(m.roughness * mr.g, 0.0, 1.0);
    s.metallic = clamp(m.metallic * mr.b, 0.0, 1.0);
    float ao = sample_material(m, SLOT_OCCLUSION, uv0, uv1).r;
    s.occlusion = 1.0 + m.occlusion_strength * (ao - 1.0);
    s.emissive = max(m.emissive.rgb * sample_material(m, SLOT_EMISSIVE, uv0, uv1).rgb, 0.0);
    vec3 n = safe_normalize(geometric_normal);
    vec4 t = tangent;
    if (!front_facing && m.double_sided != 0u) {
        // glTF reverses the back's normal: the whole tangent frame turns over (w too, so
        // the bitangent cross(n, t) * w does), and the normal map's normal with it
        n = -n;
        t = -t;
    }
    // Without a normal map the normal is the vertex normal: the default texel, 128 in
    // UNORM8, decodes to 2 * 128 / 255 - 1 = 0.0039 in x and y and would tilt every such
    // surface by 0.3 degrees (+0.8 % light from a sun 65 degrees from the zenith).
    if (m.tex[SLOT_NORMAL] == TEXTURE_FLAT_NORMAL) {
        s.normal = n;
    } else {
        vec3 n_ts = decode_normal_map(sample_material(m, SLOT_NORMAL, uv0, uv1));
        s.normal = perturb_normal(n, t, n_ts, m.normal_scale);
    }
    return s;
}

bool alpha_rejected(uint material_index, vec2 uv0, vec2 uv1, vec4 vertex_color) {
    Material m = materials[material_index];
    if (m.alpha_mode != ALPHA_MASK) return false;
    float a = m.base_color.a * sample_material(m, SLOT_BASE_COLOR, uv0, uv1).a * vertex_color.a;
    return a < m.alpha_cutoff;
}

#endif
