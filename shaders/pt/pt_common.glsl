// Path-tracing helpers independent of the ray-tracing stages: low-discrepancy samples,
// robust ray origins, multiple importance sampling, environment and emitter sampling.
#ifndef HIMALAYA_PT_COMMON_GLSL
#define HIMALAYA_PT_COMMON_GLSL

#include "brdf.glsl"
#include "color.glsl"
#include "hash.glsl"
#include "sampling.glsl"

// Kronecker (R_d) low-discrepancy sequence, one 2D pair per path vertex dimension, with
// a per-pixel Cranley-Patterson rotation so neighbouring pixels are decorrelated.
// alpha_k = fractional powers of the plastic number's generalization (Roberts 2018).
vec2 ld_sample(uint pixel_seed, uint sample_index, uint dimension) {
    const float g = 1.32471795724474602596;  // plastic number: R2
    vec2 alpha = vec2(1.0 / g, 1.0 / (g * g));
    uint h1 = pcg_hash(pixel_seed ^ (dimension * 0x9E3779B9u));
    uint h2 = pcg_hash(h1 + 0x632BE5ABu);
    vec2 offset = vec2(float(h1 >> 8), float(h2 >> 8)) * (1.0 / 16777216.0);
    // a different irrational step per dimension pair keeps the dimensions independent
    vec2 step = fract(alpha * (1.0 + float(dimension) * 0.618033988749895));
    return min(fract(offset + step * float(sample_index)), vec2(ONE_MINUS_EPSILON));
}

// Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection" (Ray
// Tracing Gems, ch. 6): move the origin off the surface by a few ULPs of its own
// magnitude along the geometric normal, so it holds far from the world origin too.
// The hit position is interpolated in object space and transformed once, so its error
// is about one ULP of the world position: 16 ULPs (the paper uses 256 for positions
// interpolated in world space) keep the offset small next to the geometry.
vec3 offset_ray(vec3 p, vec3 n) {
    const float origin = 1.0 / 32.0;
    const float float_scale = 1.0 / 65536.0;
    const float int_scale = 16.0;
    ivec3 of_i = ivec3(int_scale * n);
    vec3 p_i = vec3(
        intBitsToFloat(floatBitsToInt(p.x) + (p.x < 0.0 ? -of_i.x : of_i.x)),
        intBitsToFloat(floatBitsToInt(p.y) + (p.y < 0.0 ? -of_i.y : of_i.y)),
        intBitsToFloat(floatBitsToInt(p.z) + (p.z < 0.0 ? -of_i.z : of_i.z)));
    return vec3(abs(p.x) < origin ? p.x + float_scale * n.x : p_i.x,
                abs(p.y) < origin ? p.y + float_scale * n.y : p_i.y,
                abs(p.z) < origin ? p.z + float_scale * n.z : p_i.z);
}

float power_heuristic(float pdf_a, float pdf_b) {
    float a2 = pdf_a * pdf_a;
    float b2 = pdf_b * pdf_b;
    return a2 + b2 > 0.0 ? a2 / (a2 + b2) : 0.0;
}

bool finite3(vec3 v) { return !any(isnan(v)) && !any(isinf(v)); }

// Index i with cdf[i] <= u < cdf[i + 1] in a CDF of n + 1 entries (cdf[0] = 0).
#define CDF_SEARCH(cdf, base, n, u, result) {                                      \
    uint lo_ = 0u, hi_ = (n);                                                      \
    while (lo_ + 1u < hi_) {                                                       \
        uint mid_ = (lo_ + hi_) >> 1u;                                             \
        if (cdf[(base) + mid_] <= (u)) lo_ = mid_; else hi_ = mid_;                \
    }                                                                              \
    result = lo_;                                                                  \
}

#endif
