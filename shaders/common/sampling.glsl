// Sample generation shared by the IBL baker and the path tracer. Every function maps
// u in [0, 1)^2 to a direction and is exercised by tests/numerics.
#ifndef HIMALAYA_SAMPLING_GLSL
#define HIMALAYA_SAMPLING_GLSL

#include "brdf.glsl"

// Van der Corput radical inverse in base 2 and the Hammersley point i of n.
float radical_inverse_vdc(uint bits) {
    bits = (bits << 16u) | (bits >> 16u);
    bits = ((bits & 0x55555555u) << 1u) | ((bits & 0xAAAAAAAAu) >> 1u);
    bits = ((bits & 0x33333333u) << 2u) | ((bits & 0xCCCCCCCCu) >> 2u);
    bits = ((bits & 0x0F0F0F0Fu) << 4u) | ((bits & 0xF0F0F0F0u) >> 4u);
    bits = ((bits & 0x00FF00FFu) << 8u) | ((bits & 0xFF00FF00u) >> 8u);
    return float(bits) * 2.3283064365386963e-10;
}
vec2 hammersley(uint i, uint n) { return vec2(float(i) / float(n), radical_inverse_vdc(i)); }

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
vec3 sample_ggx_half(vec2 u, float alpha) {
    float a2 = alpha * alpha;
    float cos2 = (1.0 - u.x) / max(1.0 + (a2 - 1.0) * u.x, 1e-30);
    float cos_t = sqrt(clamp(cos2, 0.0, 1.0));
    float sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
    float phi = 2.0 * PI * u.y;
    return vec3(sin_t * cos(phi), sin_t * sin(phi), cos_t);
}

#endif
