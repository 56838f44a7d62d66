// Sample generation shared by the IBL baker and the path tracer. Every sampler maps
// u in [0, 1)^2 to a unit direction and is exercised by tests/numerics.
#ifndef HIMALAYA_SAMPLING_GLSL
#define HIMALAYA_SAMPLING_GLSL

#include "brdf.glsl"

// The largest float below 1: samples stay in [0, 1) even where rounding would reach 1.
const float ONE_MINUS_EPSILON = 0.99999994;

// Van der Corput radical inverse in base 2 and the Hammersley point i of n. The reversed
// bits keep their top 24, which float32 holds exactly: float(bits) would round values
// above 1 - 2^-25 up to 1.0 (from i = 2^25 - 1 on).
float radical_inverse_vdc(uint bits) {
    bits = (bits << 16u) | (bits >> 16u);
    bits = ((bits & 0x55555555u) << 1u) | ((bits & 0xAAAAAAAAu) >> 1u);
    bits = ((bits & 0x33333333u) << 2u) | ((bits & 0xCCCCCCCCu) >> 2u);
    bits = ((bits & 0x0F0F0F0Fu) << 4u) | ((bits & 0xF0F0F0F0u) >> 4u);
    bits = ((bits & 0x00FF00FFu) << 8u) | ((bits & 0xFF00FF00u) >> 8u);
    return float(bits >> 8u) * 5.9604644775390625e-8;  // 2^-24
}
vec2 hammersley(uint i, uint n) {
    return vec2(min(float(i) / float(n), ONE_MINUS_EPSILON), radical_inverse_vdc(i));
}

// An orthonormal basis around unit n without a branch on n's direction
// (Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017).
void orthonormal_basis(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}
vec3 to_world(vec3 local, vec3 n) {
    vec3 t, b;
    orthonormal_basis(n, t, b);
    return t * local.x + b * local.y + n * local.z;
}

// Cosine-weighted hemisphere around +Z; pdf = cos(theta) / PI.
vec3 sample_cosine_hemisphere(vec2 u) {
    float r = sqrt(u.x);
    float phi = 2.0 * PI * u.y;
    return vec3(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u.x)));
}

// GGX half vector around +Z distributed as D(h) cos(theta_h); pdf(h) = D * NoH.
// tan^2(theta) = a2 u / (1 - u) is built as the unnormalized (alpha sqrt(u), sqrt(1 - u)):
// cos(theta) from (1 - u) / (1 + (a2 - 1) u) would round sin(theta) of a sharp lobe to a
// few discrete values (one ulp of cos near 1 is theta = 3.5e-4, alpha 0.002 is the lobe).
vec3 sample_ggx_half(vec2 u, float alpha) {
    float s = abs(alpha) * sqrt(u.x);
    float phi = 2.0 * PI * u.y;
    return safe_normalize(vec3(s * cos(phi), s * sin(phi), sqrt(max(0.0, 1.0 - u.x))));
}

// A GGX normal visible from V (local frame, +Z the macro normal, V.z >= 0; V below the
// horizon is treated as grazing), by sampling a spherical cap in the stretched hemisphere
// configuration (Dupuy & Benyoub 2023, "Sampling Visible GGX Normals with Spherical Caps";
// the distribution of Heitz 2018). Its density is pdf_ggx_vndf, and the reflected
// direction reflect(-V, H) has density pdf_ggx_vndf_reflected.
vec3 sample_ggx_vndf(vec3 V, vec2 u, float alpha) {
    vec3 v = safe_normalize(vec3(alpha * V.xy, max(V.z, 0.0)));
    float phi = 2.0 * PI * u.x;
    float z = fma(1.0 - u.y, 1.0 + v.z, -v.z);
    float sin_t = sqrt(saturate(1.0 - z * z));
    vec3 h = vec3(sin_t * cos(phi), sin_t * sin(phi), z) + v;
    return safe_normalize(vec3(alpha * h.xy, max(h.z, 0.0)));
}

// Density per solid angle of sample_ggx_vndf: D_V(H) = G1(V) max(0, V.H) D(H) / N.V,
// 0 for H under the surface. The vector form takes V and H in the local frame and keeps
// the precision of a sharp lobe (1 - NoH^2 from H.xy); the scalar form is for callers that
// only have the cosines, and inherits the rounding of NoH near 1.
float pdf_ggx_vndf(float NoV, float NoH, float VoH, float alpha) {
    if (!(NoH > 0.0)) return 0.0;
    return smith_ggx_g1_over_nov(NoV, alpha) * max(VoH, 0.0) * D_GGX(min(NoH, 1.0), alpha);
}
float pdf_ggx_vndf(vec3 V, vec3 H, float alpha) {
    if (!(H.z > 0.0)) return 0.0;
    float D = D_GGX_sin2(min(H.z, 1.0), saturate(dot(H.xy, H.xy)), alpha);
    return smith_ggx_g1_over_nov(V.z, alpha) * max(dot(V, H), 0.0) * D;
}
// Density of L = reflect(-V, H) when H comes from sample_ggx_vndf: D_V(H) / (4 V.H).
float pdf_ggx_vndf_reflected(vec3 V, vec3 H, float alpha) {
    if (!(H.z > 0.0 && dot(V, H) > 0.0)) return 0.0;
    float D = D_GGX_sin2(min(H.z, 1.0), saturate(dot(H.xy, H.xy)), alpha);
    return 0.25 * smith_ggx_g1_over_nov(V.z, alpha) * D;
}

#endif
