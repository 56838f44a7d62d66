// Direct light from the scene's lights and image-based light from the environment.
#ifndef HIMALAYA_LIGHTING_GLSL
#define HIMALAYA_LIGHTING_GLSL

#include "ambient_occlusion.glsl"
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
// What screen-space ambient occlusion says of a pixel: its bent normal (the mean open
// direction, unit) and its cosine-weighted visibility. No occlusion: (N, 1).
struct AmbientOcclusion {
    vec3 bent;
    float visibility;
};

AmbientOcclusion no_ambient_occlusion(vec3 N) { return AmbientOcclusion(N, 1.0); }

// The diffuse lobe's share of ambient light that reaches the surface, per channel: the
// measured visibility with the light that bounces off the (same-albedo) surroundings
// added back (Jimenez's multi-bounce fit), or the material's occlusion (glTF's plain
// factor) where that is lower: the two see the same crevices, so they do not multiply.
vec3 ambient_diffuse_visibility(Surface s, AmbientOcclusion ao) {
    vec3 v = vec3(1.0);
    if (ao.visibility < 1.0) {
        v = min(gtao_multibounce(ao.visibility, diffuse_color(s.base_color, s.metallic)),
                vec3(1.0));
    }
    return min(v, vec3(s.occlusion));
}

// The specular lobe's share: its reflection cone against the visibility cone around the
// bent normal, relative to the same against the open hemisphere (so no occlusion is
// exactly 1), with the multi-bounce fit on the specular colour; or the material's.
vec3 ambient_specular_visibility(Surface s, vec3 N, vec3 R, vec3 f0, AmbientOcclusion ao) {
    vec3 v = vec3(1.0);
    if (ao.visibility < 1.0) {  // as the diffuse: no work where nothing is occluded
        float open = gtao_specular_visibility(N, ao.bent, ao.visibility, R,
                                              perceptual_to_alpha(s.roughness));
        v = min(gtao_multibounce(open, f0), vec3(1.0));
    }
    return min(v, vec3(s.occlusion));
}

vec3 image_based_light(Surface s, vec3 V, vec2 dfg, vec3 compensation, AmbientOcclusion ao) {
    if (g_frame.prefiltered_cubemap == 0u) return vec3(0.0);
    vec3 N = s.normal;
    vec3 R = reflect(-V, N);
    vec3 f0 = specular_f0(s.base_color, s.metallic);
    // the diffuse light arrives mostly from where the surroundings leave it open
    vec3 irradiance = texture(bindless_cubemaps[nonuniformEXT(g_frame.irradiance_cubemap)],
                              ao.bent).rgb;
    float lod = s.roughness * g_frame.prefiltered_mips;
    vec3 prefiltered =
        textureLod(bindless_cubemaps[nonuniformEXT(g_frame.prefiltered_cubemap)], R, lod).rgb;
    // E: the specular lobe's directional albedo; the diffuse lobe is weighted by the
    // mean of its (1 - F), as the direct light's is by its (1 - F) per light
    vec3 E = f0 * dfg.x + dfg.y;
    vec3 specular = prefiltered * E * compensation * ambient_specular_visibility(s, N, R, f0, ao);
    vec3 diffuse = irradiance * diffuse_color(s.base_color, s.metallic)
                 * diffuse_fresnel_weight(f0, saturate(dot(N, V)))
                 * ambient_diffuse_visibility(s, ao);
    return (diffuse + specular) * g_frame.env_intensity;
}

vec3 image_based_light(Surface s, vec3 V, vec2 dfg, vec3 compensation) {
    return image_based_light(s, V, dfg, compensation, no_ambient_occlusion(s.normal));
}

// (A, B) of the split sum; without a baked LUT, a lobe that reflects everything and
// needs no compensation (A + B = 1).
vec2 brdf_lut(float NoV, float perceptual_roughness) {
    if (g_frame.brdf_lut == 0u) return vec2(1.0, 0.0);
    return texture(bindless_textures[nonuniformEXT(g_frame.brdf_lut)],
                   vec2(NoV, perceptual_roughness)).rg;
}

#endif
