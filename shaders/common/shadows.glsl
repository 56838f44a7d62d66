// Cascaded shadow maps of the sun: cascade selection by view depth, normal-offset and
// slope bias, PCF over (2r+1)^2 bilinear compare taps, blending across cascade borders
// and a fade at the shadow distance. Reverse-Z: nearer the light is larger depth.
// The includer declares `u_shadow_map` (sampler2DArrayShadow, compare GREATER_OR_EQUAL)
// and defines CASCADES_BINDING for the cascades block (shadow_cascades.glsl).
#ifndef HIMALAYA_SHADOWS_GLSL
#define HIMALAYA_SHADOWS_GLSL

#include "brdf.glsl"  // saturate
#include "frame.glsl"
#include "shadow_cascades.glsl"

float shadow_pcf(uint cascade, vec3 world) {
    vec4 clip = u_cascades.view_proj[cascade] * vec4(world, 1.0);
    vec3 ndc = clip.xyz / clip.w;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0))) || ndc.z > 1.0) {
        return 1.0;
    }
    float ref = ndc.z + u_cascades.constant_bias;
    float texel = 1.0 / u_cascades.map_size;
    int r = u_cascades.pcf_radius;
    float sum = 0.0;
    float count = 0.0;
    for (int y = -r; y <= r; ++y) {
        for (int x = -r; x <= r; ++x) {
            vec2 offset = vec2(x, y) * texel;
            sum += texture(u_shadow_map, vec4(uv + offset, float(cascade), ref));
            count += 1.0;
        }
    }
    return sum / count;
}

// Visibility of the sun at `world` with geometric normal `n`, seen at view depth `depth`.
float sun_visibility(vec3 world, vec3 n, float depth) {
    uint count = u_cascades.count;
    if (count == 0u) return 1.0;
    uint cascade = count;
    for (uint i = 0u; i < count; ++i) {
        if (depth <= u_cascades.splits[i]) {
            cascade = i;
            break;
        }
    }
    if (cascade == count) return 1.0;  // beyond the shadow distance
    // the normal offset grows with the cascade's texel size in world units
    float near = cascade == 0u ? 0.0 : u_cascades.splits[cascade - 1u];
    float far = u_cascades.splits[cascade];
    float texel_world = 2.0 / (u_cascades.map_size *
        length(vec3(u_cascades.view_proj[cascade][0][0],
                    u_cascades.view_proj[cascade][1][0],
                    u_cascades.view_proj[cascade][2][0])));
    vec3 offset = n * texel_world * u_cascades.normal_offset;
    float v = shadow_pcf(cascade, world + offset);
    // blend into the next cascade over the last part of this one
    float band = u_cascades.blend_band * (far - near);
    if (band > 0.0 && depth > far - band) {
        float t = (depth - (far - band)) / band;
        float next = cascade + 1u < count ? shadow_pcf(cascade + 1u, world + offset * 2.0) : 1.0;
        v = mix(v, next, t);
    }
    // fade out towards the shadow distance
    float last = u_cascades.splits[count - 1u];
    float fade_start = u_cascades.fade_start * last;
    if (depth > fade_start) v = mix(v, 1.0, saturate((depth - fade_start) / max(last - fade_start, 1e-4)));
    return v;
}

#endif
