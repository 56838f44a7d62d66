// Sampling of GGX's distribution of visible normals (Heitz 2018, "Sampling the GGX
// Distribution of Visible Normals"), for integrals seen from one view direction. Prefixed
// ibl_ and kept with the baker so that it neither depends on nor shadows the shared
// sampling.glsl.
#ifndef HIMALAYA_IBL_VNDF_GLSL
#define HIMALAYA_IBL_VNDF_GLSL

#include "brdf.glsl"

// A half vector around +Z for the view direction v (unit, v.z > 0), distributed as
// G1(v) max(0, v.h) D(h) / v.z. Reflecting v about it gives l with
// pdf(l) = G1(v) D(h) / (4 v.z), so a BRDF sample's weight f (n.l) / pdf is F G2 / G1(v).
vec3 ibl_sample_vndf(vec2 u, vec3 v, float alpha) {
    vec3 vh = normalize(vec3(alpha * v.x, alpha * v.y, v.z));
    float len2 = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = len2 > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(len2) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(u.x);
    float phi = 2.0 * PI * u.y;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    return normalize(vec3(alpha * nh.x, alpha * nh.y, max(nh.z, 0.0)));
}

// Smith's masking term G1 of GGX for a direction with cosine n_dot_x to the normal.
float ibl_smith_g1(float n_dot_x, float alpha) {
    float a2 = alpha * alpha;
    return 2.0 * n_dot_x / (n_dot_x + sqrt(a2 + (1.0 - a2) * n_dot_x * n_dot_x));
}

#endif
