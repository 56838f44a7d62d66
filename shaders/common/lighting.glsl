// Direct light from the scene's lights and image-based light from the environment.
#ifndef HIMALAYA_LIGHTING_GLSL
#define HIMALAYA_LIGHTING_GLSL

#include "brdf.glsl"
#include "frame.glsl"
#include "material.glsl"
#include "scene.glsl"

// Reflected radiance of light arriving from direction L with irradiance E (on a surface
// facing it), including the multiple-scattering compensation of the specular lobe.
vec3 shade(Surface s, vec3 V, vec3 L, vec3 E, vec3 compensation) {
    BrdfSample b = eval_brdf(s.normal, V, L, s.base_color, s.metallic, s.roughness);
    return (b.diffuse + b.specular * compensation) * E * saturate(dot(s.normal, L));
}

// glTF KHR_lights_punctual falloff: inverse square, windowed to reach 0 at `range`.
float range_window(float d, float range) {
    if (range <= 0.0) return 1.0;
    float r = d / range;
    float r2 = r * r;
    return saturate(1.0 - r2 * r2) * saturate(1.0 - r2 * r2);
}

vec3 punctual_light(Surface s, vec3 P, vec3 V, vec3 compensation, uint i) {
    Light l = lights[i];
    uint type = uint(l.direction_type.w);
    vec3 L;
    vec3 E = l.color_intensity.rgb;
    if (type == LIGHT_DIRECTIONAL) {
        L = -l.direction_type.xyz;
    } else {
        vec3 to_light = l.position_range.xyz - P;
        float d2 = max(dot(to_light, to_light), 1e-8);
        float d = sqrt(d2);
        L = to_light / d;
        E *= range_window(d, l.position_range.w) / d2;
        if (type == LIGHT_SPOT) {
            float cos_inner = l.cone.x;
            float cos_outer = l.cone.y;
            float cd = dot(-L, l.direction_type.xyz);
            E *= smoothstep(cos_outer, max(cos_inner, cos_outer + 1e-4), cd);
        }
    }
    return shade(s, V, L, E, compensation);
}

// Every light but the sun (the sun is lit separately, with shadows).
vec3 punctual_lights(Surface s, vec3 P, vec3 V, vec3 compensation) {
    vec3 sum = vec3(0.0);
    for (uint i = 0u; i < g_frame.light_count; ++i) {
        if (i + 1u == g_frame.sun_light) continue;
        sum += punctual_light(s, P, V, compensation, i);
    }
    return sum;
}

// Split-sum image-based light (Karis 2013): irradiance for the diffuse lobe, the
// prefiltered environment at the roughness's mip for the specular lobe.
vec3 image_based_light(Surface s, vec3 V, vec2 dfg, vec3 compensation) {
    if (g_frame.prefiltered_cubemap == 0u) return vec3(0.0);
    vec3 N = s.normal;
    vec3 R = reflect(-V, N);
    vec3 f0 = specular_f0(s.base_color, s.metallic);
    vec3 irradiance = texture(bindless_cubemaps[nonuniformEXT(g_frame.irradiance_cubemap)], N).rgb;
    float lod = s.roughness * g_frame.prefiltered_mips;
    vec3 prefiltered =
        textureLod(bindless_cubemaps[nonuniformEXT(g_frame.prefiltered_cubemap)], R, lod).rgb;
    // E: the specular lobe's directional albedo. Light it reflects does not reach the
    // diffuse layer, as (1 - F) weights the diffuse lobe of the direct light.
    vec3 E = f0 * dfg.x + dfg.y;
    vec3 specular = prefiltered * E * compensation;
    vec3 diffuse = irradiance * diffuse_color(s.base_color, s.metallic) * (1.0 - E);
    return (diffuse + specular) * s.occlusion * g_frame.env_intensity;
}

// (A, B) of the split sum; without a baked LUT, a lobe that reflects everything and
// needs no compensation (A + B = 1).
vec2 brdf_lut(float NoV, float perceptual_roughness) {
    if (g_frame.brdf_lut == 0u) return vec2(1.0, 0.0);
    return texture(bindless_textures[nonuniformEXT(g_frame.brdf_lut)],
                   vec2(NoV, perceptual_roughness)).rg;
}

#endif
