// Ground-truth ambient occlusion (Jimenez et al. 2016, "Practical Realtime Strategies for
// Accurate Indirect Occlusion"): the closed-form integrals of one slice, the multi-bounce
// fit, and the specular occlusion of a bent visibility cone. Shared by the GTAO pass and
// the lighting that uses its result; tested against float64 numpy in tests/numerics.
//
// A slice is the plane through the view direction V and a screen direction; angles in it
// are measured from V, positive toward the screen direction. n is the angle of the
// normal projected into the slice, h_minus <= n <= h_plus the two horizons (each clamped
// to n -+ pi/2, the hemisphere's edge).
#ifndef HIMALAYA_AMBIENT_OCCLUSION_GLSL
#define HIMALAYA_AMBIENT_OCCLUSION_GLSL

#include "brdf.glsl"

const float AO_HALF_PI = 1.57079632679489662;

// The cosine-weighted visible arc from V to horizon h of one side:
// integral over theta in [0, h] of cos(theta - n) |sin theta| d theta, signed so that the
// two sides add: arc(h_plus, n) + arc(h_minus, n).
float gtao_arc(float h, float n) {
    float s = sin(h);
    return 0.5 * cos(n) * s * s + sin(n) * (0.5 * h - 0.25 * sin(2.0 * h));
}

// The slice's visibility integral between its horizons, and the same with nothing in the
// way (horizons at n -+ pi/2): cos(n) + n sin(n).
float gtao_slice_visibility(float h_minus, float h_plus, float n) {
    return gtao_arc(h_plus, n) + gtao_arc(h_minus, n);
}

float gtao_slice_open(float n) { return cos(n) + n * sin(n); }

// The antiderivatives of the bent normal's components along V and along the slice's
// in-plane axis, of cos(theta) and sin(theta) times cos(theta - n) sin(theta).
vec2 gtao_bent_antiderivative(float h, float n) {
    float c = cos(h), s = sin(h);
    return vec2(-cos(n) * c * c * c + sin(n) * s * s * s,
                cos(n) * s * s * s + sin(n) * (c * c * c - 3.0 * c)) / 3.0;
}

// The slice's unoccluded directions summed with cosine weight, as (along V, along the
// slice axis): the integral of the unit direction times cos(theta - n) |sin theta|
// between the horizons.
vec2 gtao_slice_bent(float h_minus, float h_plus, float n) {
    return gtao_bent_antiderivative(h_plus, n) + gtao_bent_antiderivative(h_minus, n)
         - 2.0 * gtao_bent_antiderivative(0.0, n);
}

// Light that reaches an occluded point after bouncing off its surroundings, taken to
// have the point's albedo: Jimenez et al.'s cubic fit of visibility to multi-bounce
// visibility, per colour channel.
vec3 gtao_multibounce(float visibility, vec3 albedo) {
    vec3 a = 2.0404 * albedo - 0.3324;
    vec3 b = -4.7951 * albedo + 0.6417;
    vec3 c = 2.7552 * albedo + 0.6903;
    float v = saturate(visibility);
    return max(vec3(v), ((v * a + b) * v + c) * v);
}

// The solid angle two spherical caps (half-angle cosines cos_a, cos_b, axes cos_d apart)
// share, with Oat and Sander's (2007) smoothstep between containment and disjointness.
float cap_intersection(float cos_a, float cos_b, float cos_d) {
    float a = acos(clamp(cos_a, -1.0, 1.0));
    float b = acos(clamp(cos_b, -1.0, 1.0));
    float d = acos(clamp(cos_d, -1.0, 1.0));
    float smaller = 2.0 * PI * (1.0 - max(cos_a, cos_b));
    if (d <= abs(a - b)) return smaller;
    if (d >= a + b) return 0.0;
    float t = 1.0 - (d - abs(a - b)) / (a + b - abs(a - b));
    return smaller * smoothstep(0.0, 1.0, t);
}

// The cosine of the half-angle of the cone the GGX lobe (alpha = roughness^2) reflects
// into: twice the median half-vector angle, atan(alpha), folded to the hemisphere.
float specular_cone_cos(float alpha) {
    float a2 = alpha * alpha;
    return max((1.0 - a2) / (1.0 + a2), 0.0);
}

// The fraction of the specular lobe's cone around R that the visibility cone (around the
// unit bent normal, holding the cosine-weighted visibility) leaves open. A mirror's cone
// is a ray: open or not by whether R is inside the visibility cone.
float gtao_specular_occlusion(vec3 bent, float visibility, vec3 R, float alpha) {
    float cos_v = sqrt(saturate(1.0 - saturate(visibility)));
    float cos_s = specular_cone_cos(alpha);
    float cos_d = dot(bent, R);
    if (cos_s > 0.9999) return cos_d > cos_v ? 1.0 : 0.0;
    return saturate(cap_intersection(cos_v, cos_s, cos_d) / (2.0 * PI * (1.0 - cos_s)));
}

// What the lighting multiplies a reflection by: the lobe's share left open by the bent
// visibility cone, relative to its share of the open hemisphere around the normal N (the
// lobe's part below the horizon is the split sum's business, not occlusion's), so that a
// visibility of 1 is exactly 1; without an open share to compare with, the visibility.
float gtao_specular_visibility(vec3 N, vec3 bent, float visibility, vec3 R, float alpha) {
    if (visibility >= 0.999) return 1.0;
    float open = gtao_specular_occlusion(N, 1.0, R, alpha);
    float seen = gtao_specular_occlusion(bent, visibility, R, alpha);
    return open > 1e-4 ? saturate(seen / open) : saturate(visibility);
}

#endif
