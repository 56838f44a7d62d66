#version 460
// tests/numerics harness for brdf.glsl: row i calls the function chosen by head.x on the
// row's arguments and writes up to two vec4 results to Out[2i], Out[2i + 1].
#include "brdf.glsl"

layout(local_size_x = 64) in;

struct Row {
    uvec4 head;  // x: op; yzw: integer arguments
    vec4 a;
    vec4 b;
    vec4 c;
    vec4 d;
};
layout(set = 2, binding = 0, std430) readonly buffer In { Row rows[]; } in_;
layout(set = 2, binding = 1, std430) writeonly buffer Out { vec4 v[]; } out_;

const uint OP_D_GGX = 0u;
const uint OP_V_SMITH = 1u;
const uint OP_F_SCHLICK3 = 2u;
const uint OP_F_SCHLICK1 = 3u;
const uint OP_ALPHA = 4u;
const uint OP_MATERIAL = 5u;
const uint OP_ENERGY = 6u;
const uint OP_EVAL = 7u;
const uint OP_PERTURB = 8u;
const uint OP_SAFE_NORMALIZE = 9u;
const uint OP_SATURATE = 10u;
const uint OP_G1_OVER_NOV = 11u;
const uint OP_DIFFUSE_FRESNEL = 12u;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    Row r = in_.rows[i];
    vec4 x = vec4(0.0);
    vec4 y = vec4(0.0);
    switch (r.head.x) {
    case OP_D_GGX:
        x.x = D_GGX(r.a.x, r.a.y);
        break;
    case OP_V_SMITH:
        x.x = V_SmithGGXCorrelated(r.a.x, r.a.y, r.a.z);
        break;
    case OP_F_SCHLICK3:
        x.xyz = F_Schlick(r.a.xyz, r.a.w);
        break;
    case OP_F_SCHLICK1:
        x.x = F_Schlick(r.a.x, r.a.y, r.a.z);
        break;
    case OP_ALPHA:
        x.x = perceptual_to_alpha(r.a.x);
        break;
    case OP_MATERIAL:
        x.xyz = specular_f0(r.a.xyz, r.a.w);
        y.xyz = diffuse_color(r.a.xyz, r.a.w);
        break;
    case OP_ENERGY:
        x.xyz = energy_compensation(r.a.xyz, r.b.xy);
        break;
    case OP_EVAL: {
        // a: N, metallic; b: V, perceptual roughness; c: L; d: base colour
        BrdfSample s = eval_brdf(r.a.xyz, r.b.xyz, r.c.xyz, r.d.xyz, r.a.w, r.b.w);
        x.xyz = s.diffuse;
        y.xyz = s.specular;
        break;
    }
    case OP_PERTURB:
        // a: N; b: tangent with handedness; c: tangent-space normal, scale
        x.xyz = perturb_normal(r.a.xyz, r.b, r.c.xyz, r.c.w);
        break;
    case OP_SAFE_NORMALIZE:
        x.xyz = safe_normalize(r.a.xyz);
        y.xyz = safe_normalize(r.a.xyz, r.b.xyz);
        break;
    case OP_SATURATE:
        x.x = saturate(r.a.x);
        break;
    case OP_G1_OVER_NOV:
        x.x = smith_ggx_g1_over_nov(r.a.x, r.a.y);
        break;
    case OP_DIFFUSE_FRESNEL:
        x.xyz = diffuse_fresnel_weight(r.a.xyz, r.a.w);
        break;
    default:
        x = vec4(-1.0);
        break;
    }
    out_.v[2u * i] = x;
    out_.v[2u * i + 1u] = y;
}
