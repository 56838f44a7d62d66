// The glTF metallic-roughness BRDF: Lambert diffuse + Cook-Torrance specular (GGX,
// height-correlated Smith visibility, Schlick Fresnel), with the numerical guards that
// keep roughness 0, N.V = 0 and zero-length vectors finite. One source for the raster
// path, the path tracer and the IBL baker. Checked against float64 numpy references by
// tests/numerics.
#ifndef HIMALAYA_BRDF_GLSL
#define HIMALAYA_BRDF_GLSL

const float PI = 3.14159265358979323846;
const float INV_PI = 0.31830988618379067154;
// Perceptual roughness below this turns GGX into a spike that float32 cannot sample or
// integrate; a mirror is shaded as this (Filament uses the same bound for highp).
const float MIN_PERCEPTUAL_ROUGHNESS = 0.045;
// N.V is clamped away from 0 so the visibility term stays finite at grazing angles.
const float MIN_N_DOT_V = 1e-4;

// Unit vector of v, or `fallback` when v is zero or not finite. Vectors whose squared
// length would underflow or overflow float32 are rescaled first, so 1e-20 and 1e20 keep
// their direction (one made only of denormals may take the fallback: GPUs flush them).
// Both tests are written so that NaN fails them, with no negated compare to rewrite.
vec3 safe_normalize(vec3 v, vec3 fallback) {
    float len2 = dot(v, v);
    if (len2 > 1e-30 && len2 < 1e30) return v * inversesqrt(len2);
    // Rescale by a power of two so the largest component lies in [0.5, 1): exact, and no
    // reciprocal of a huge m that would be denormal. Zero stays zero; Inf and NaN stay
    // non-finite (max may drop a NaN, the NaN component itself remains).
    int e;
    frexp(max(max(abs(v.x), abs(v.y)), abs(v.z)), e);
    vec3 w = ldexp(v, ivec3(-e));
    float w2 = dot(w, w);
    if (w2 > 0.1 && w2 < 4.0) return w * inversesqrt(w2);
    return fallback;
}
vec3 safe_normalize(vec3 v) { return safe_normalize(v, vec3(0.0, 0.0, 1.0)); }

float saturate(float x) { return clamp(x, 0.0, 1.0); }

float perceptual_to_alpha(float perceptual_roughness) {
    float r = clamp(perceptual_roughness, MIN_PERCEPTUAL_ROUGHNESS, 1.0);
    return r * r;
}

// GGX / Trowbridge-Reitz normal distribution (Walter et al. 2007), alpha = perceptual
// roughness squared, with sin2_h = 1 - NoH^2 given directly. The usual form
// NoH^2 (a2 - 1) + 1 cancels near the peak: at alpha 0.002 one float32 ulp of NoH^2 is
// 1.5% of it, 3% of D. Callers with vectors pass |N x H|^2, which keeps its precision.
float D_GGX_sin2(float NoH, float sin2_h, float alpha) {
    float a2 = alpha * alpha;
    float f = sin2_h + NoH * NoH * a2;
    return a2 / (PI * max(f * f, 1e-30));
}
// NoH in [0, 1] (callers saturate); (1 - NoH)(1 + NoH) is exact where 1 - NoH^2 is not.
float D_GGX(float NoH, float alpha) {
    return D_GGX_sin2(NoH, (1.0 - NoH) * (1.0 + NoH), alpha);
}

// Height-correlated Smith visibility V = G / (4 N.L N.V) (Heitz 2014).
float V_SmithGGXCorrelated(float NoV, float NoL, float alpha) {
    float a2 = alpha * alpha;
    float ggxl = NoV * sqrt((NoL - NoL * a2) * NoL + a2);
    float ggxv = NoL * sqrt((NoV - NoV * a2) * NoV + a2);
    return 0.5 / max(ggxv + ggxl, 1e-12);
}

// Smith GGX masking divided by N.V, G1(V) / N.V = 2 / (N.V + sqrt(a2 + (1 - a2) N.V^2)),
// which stays finite at N.V = 0 where G1 / N.V would be 0 / 0.
float smith_ggx_g1_over_nov(float NoV, float alpha) {
    float a2 = alpha * alpha;
    float nov = max(NoV, 0.0);
    return 2.0 / max(nov + sqrt((nov - nov * a2) * nov + a2), 1e-12);
}

// Schlick's Fresnel approximation with f90 = 1.
vec3 F_Schlick(vec3 f0, float VoH) {
    float m = saturate(1.0 - VoH);
    float m2 = m * m;
    float f = m2 * m2 * m;
    return f + f0 * (1.0 - f);
}
float F_Schlick(float f0, float f90, float VoH) {
    float m = saturate(1.0 - VoH);
    float m2 = m * m;
    return f0 + (f90 - f0) * (m2 * m2 * m);
}

// Specular reflectance at normal incidence and diffuse albedo of a glTF material
// (dielectric F0 = 0.04, i.e. IOR 1.5).
vec3 specular_f0(vec3 base_color, float metallic) {
    return mix(vec3(0.04), base_color, saturate(metallic));
}
vec3 diffuse_color(vec3 base_color, float metallic) {
    return base_color * (1.0 - saturate(metallic));
}

// What the diffuse lobe of eval_brdf reflects of light arriving evenly from every
// direction, per unit of diffuse_color: the cosine-weighted mean over the hemisphere of
// its (1 - F(v.h)), which is (1 - f0) (1 - C(n.v)) with C the cosine-weighted mean of
// (1 - v.h)^5: 0 head-on, 0.028 at grazing, fit here to a quadrature within 5e-4.
// Image-based and baked light weight their diffuse lobe by it, as the path tracer does
// sample by sample.
vec3 diffuse_fresnel_weight(vec3 f0, float NoV) {
    float c = 0.0277 * pow(1.0 - saturate(NoV), 2.525);
    return (1.0 - f0) * (1.0 - c);
}

// Energy lost to single scattering, given the split-sum directional albedo E(N.V, alpha)
// of the specular lobe with F0 = 1 (dfg.x + dfg.y of the BRDF LUT); the multiple
// scattering compensation scales the specular lobe by this (Fdez-Aguera 2019, Filament).
vec3 energy_compensation(vec3 f0, vec2 dfg) {
    // an albedo above 1 (LUT rounding) would make the factor remove energy
    float e = clamp(dfg.x + dfg.y, 1e-4, 1.0);
    return 1.0 + f0 * (1.0 / e - 1.0);
}

struct BrdfSample {
    vec3 diffuse;   // BRDF value of the diffuse lobe (already / PI)
    vec3 specular;  // BRDF value of the specular lobe
};

// The BRDF for light from L seen from V, for unit N, V, L (L may be under the surface:
// both lobes are then 0). Multiply by radiance * N.L for the reflected radiance.
BrdfSample eval_brdf(vec3 N, vec3 V, vec3 L, vec3 base_color, float metallic,
                     float perceptual_roughness) {
    BrdfSample s;
    float NoL = dot(N, L);
    if (!(NoL > 0.0)) {
        s.diffuse = vec3(0.0);
        s.specular = vec3(0.0);
        return s;
    }
    float NoV = max(dot(N, V), MIN_N_DOT_V);
    vec3 H = safe_normalize(V + L, N);
    float NoH = saturate(dot(N, H));
    float VoH = saturate(dot(V, H));
    float alpha = perceptual_to_alpha(perceptual_roughness);
    vec3 f0 = specular_f0(base_color, metallic);
    vec3 F = F_Schlick(f0, VoH);
    // 1 - NoH^2 from the cross product keeps its precision where the dot has rounded to
    // ~1 (and does not care whether N is unit to the last ulp). A half vector under the
    // surface (V below it) is shaded as grazing, as the saturated NoH says.
    vec3 NxH = cross(N, H);
    float D = D_GGX_sin2(NoH, NoH > 0.0 ? saturate(dot(NxH, NxH)) : 1.0, alpha);
    s.specular = D * V_SmithGGXCorrelated(NoV, NoL, alpha) * F;
    s.diffuse = (1.0 - F) * diffuse_color(base_color, metallic) * INV_PI;
    return s;
}

// The shading normal from a tangent-space normal-map sample n_ts (in [-1, 1]^3) with the
// vertex normal N and tangent T (w: bitangent sign, 0 counts as +1), following glTF:
// normalize(TBN * (n_ts.xy * scale, n_ts.z)). Degenerate tangents (zero, not finite, or
// within 1e-4 rad of N) fall back to an arbitrary frame around N; the result is always
// unit length and finite.
vec3 perturb_normal(vec3 N, vec4 T, vec3 n_ts, float scale) {
    N = safe_normalize(N);
    vec3 fallback = normalize(abs(N.x) < 0.9 ? cross(N, vec3(1.0, 0.0, 0.0))
                                             : cross(N, vec3(0.0, 1.0, 0.0)));
    vec3 t = safe_normalize(T.xyz, fallback);
    t -= N * dot(N, t);
    // Twice is enough: when T is nearly parallel to N the first pass leaves rounding noise
    // along N itself, which would tilt the frame (or flip the normal) once normalized.
    t -= N * dot(N, t);
    float t2 = dot(t, t);
    t = t2 > 1e-8 ? t * inversesqrt(t2) : fallback;
    float sign_w = T.w < 0.0 ? -1.0 : 1.0;
    vec3 b = cross(N, t) * sign_w;
    vec3 n = vec3(n_ts.xy * scale, n_ts.z);
    return safe_normalize(t * n.x + b * n.y + N * n.z, N);
}

#endif
