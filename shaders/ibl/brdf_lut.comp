#version 460
// The split-sum DFG terms (Karis 2013) of the GGX lobe with height-correlated Smith
// visibility, at texel centres of x = N.V and y = perceptual roughness:
//   A = integral of f_spec / F * (1 - Fc) * n.l,  B = the same with Fc,  Fc = (1 - v.h)^5,
// so the specular integral is f0 * A + f90 * B and A + B is the single-scattering
// albedo E used for energy compensation. Visible-normal sampling makes each sample's
// weight G2 / G1(v), bounded by 1, which converges much faster than sampling D at
// grazing angles.
#include "brdf.glsl"
#include "sampling.glsl"
#include "vndf.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0, rg16f) uniform writeonly image2D u_lut;

#include "params/ibl_brdf_lut.glsl"

void main() {
    uvec2 id = gl_GlobalInvocationID.xy;
    uvec2 size = uvec2(imageSize(u_lut));
    if (any(greaterThanEqual(id, size))) return;
    uint samples = uint(u_params.samples);
    vec2 uv = (vec2(id) + 0.5) / vec2(size);
    float n_dot_v = max(uv.x, MIN_N_DOT_V);
    float alpha = perceptual_to_alpha(uv.y);
    vec3 v = vec3(sqrt(1.0 - n_dot_v * n_dot_v), 0.0, n_dot_v);  // n = +Z
    float g1_v = ibl_smith_g1(n_dot_v, alpha);
    vec2 dfg = vec2(0.0);
    for (uint i = 0u; i < samples; ++i) {
        vec3 h = ibl_sample_vndf(hammersley(i, samples), v, alpha);
        float v_dot_h = dot(v, h);
        vec3 l = 2.0 * v_dot_h * h - v;
        float n_dot_l = l.z;
        if (n_dot_l <= 0.0 || v_dot_h <= 0.0) continue;
        // G2 / G1(v), with G2 = 4 V (n.l)(n.v)
        float weight = 4.0 * V_SmithGGXCorrelated(n_dot_v, n_dot_l, alpha) * n_dot_l * n_dot_v
                     / g1_v;
        float m = 1.0 - v_dot_h;
        float m2 = m * m;
        float fc = m2 * m2 * m;
        dfg += vec2(1.0 - fc, fc) * weight;
    }
    imageStore(u_lut, ivec2(id), vec4(dfg / float(samples), 0.0, 0.0));
}
