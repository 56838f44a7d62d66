// Color-space helpers shared by passes. Inputs are linear, scene-referred RGB.
#ifndef HIMALAYA_COLOR_GLSL
#define HIMALAYA_COLOR_GLSL

float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

// IEC 61966-2-1 sRGB transfer function; input clamped to [0, 1].
vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    vec3 lo = c * 12.92;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(c, vec3(0.0031308)));
}

// Stephen Hill's fit of the ACES RRT+ODT (sRGB primaries in and out).
vec3 aces_fitted(vec3 color) {
    const mat3 aces_in = mat3(
        0.59719, 0.07600, 0.02840,
        0.35458, 0.90834, 0.13383,
        0.04823, 0.01566, 0.83777);
    const mat3 aces_out = mat3(
        1.60475, -0.10208, -0.00327,
        -0.53108, 1.10813, -0.07276,
        -0.07367, -0.00605, 1.07602);
    // v * v overflows float32 above 1.8e19 (and Inf gives Inf / Inf), which turned huge
    // radiance into NaN, clamped to black. The curve is flat to 1e-8 long before 1e8.
    vec3 v = clamp(aces_in * color, -1e8, 1e8);
    vec3 a = v * (v + 0.0245786) - 0.000090537;
    vec3 b = v * (0.983729 * v + 0.4329510) + 0.238081;
    return clamp(aces_out * (a / b), 0.0, 1.0);
}

// NaN never reaches the display and radiance is never negative: NaN becomes 0 and
// values clamp to [0, largest half float].
vec3 sanitize(vec3 c) {
    c = mix(c, vec3(0.0), isnan(c));
    return clamp(c, vec3(0.0), vec3(65504.0));
}

#endif
