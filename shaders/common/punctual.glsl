// What a KHR_lights_punctual light delivers at a point: the one implementation both the
// raster path (lighting.glsl) and the path tracer (pt.rgen) use, so they light alike.
// Struct-free, so the numerics harness can call it without the scene's buffers.
#ifndef HIMALAYA_PUNCTUAL_GLSL
#define HIMALAYA_PUNCTUAL_GLSL

#define LIGHT_DIRECTIONAL 0u
#define LIGHT_POINT 1u
#define LIGHT_SPOT 2u
// closest a light may be, in metres: inverse-square irradiance stays finite below it
#define PUNCTUAL_MIN_DISTANCE 1e-4
#define PUNCTUAL_FAR 1e30  // the distance reported for a directional light

// glTF's falloff window: 1 near the light, 0 from `range` on (no range: 1).
float range_window(float d, float range) {
    if (range <= 0.0) return 1.0;
    float r = d / range;
    float r2 = r * r;
    return clamp(1.0 - r2 * r2, 0.0, 1.0) * clamp(1.0 - r2 * r2, 0.0, 1.0);
}

// Irradiance on a surface facing the light at P (W/m²: intensity / d², windowed, times
// the spot cone), the unit direction L towards the light and its distance. `radiant`
// is colour × intensity (illuminance for directional lights); `cone` the cosines of the
// inner and outer cone angles; `direction` where the light points.
vec3 punctual_irradiance(uint type, vec3 position, float range, vec3 direction, vec2 cone,
                         vec3 radiant, vec3 P, out vec3 L, out float dist) {
    if (type == LIGHT_DIRECTIONAL) {
        L = -direction;
        dist = PUNCTUAL_FAR;
        return radiant;
    }
    vec3 to_light = position - P;
    float len = length(to_light);
    // a unit direction however close the light is (any one where it is at P itself)
    L = len > 0.0 ? to_light / len : vec3(0.0, 0.0, 1.0);
    dist = max(len, PUNCTUAL_MIN_DISTANCE);
    vec3 E = radiant * (range_window(dist, range) / (dist * dist));
    if (type == LIGHT_SPOT) {
        float cos_inner = cone.x;
        float cos_outer = cone.y;
        E *= smoothstep(cos_outer, max(cos_inner, cos_outer + 1e-4), dot(-L, direction));
    }
    return E;
}

#endif
