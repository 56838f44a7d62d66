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

vec3 punctual_light(Surface s, vec3 P, vec3 V, vec3 compensation, uint i) {
    vec3 L;
    float dist;
    vec3 E = light_irradiance(lights[i], P, L, dist);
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
    // E: the specular lobe's directional albedo; the diffuse lobe is weighted by the
    // mean of its (1 - F), as the direct light's is by its (1 - F) per light
    vec3 E = f0 * dfg.x + dfg.y;
    vec3 specular = prefiltered * E * compensation;
    vec3 diffuse = irradiance * diffuse_color(s.base_color, s.metallic)
                 * diffuse_fresnel_weight(f0, saturate(dot(N, V)));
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
