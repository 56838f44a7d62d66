#version 460
// tests/numerics harness for sampling.glsl: row i calls the function chosen by head.x on
// the row's arguments and writes up to two vec4 results to Out[2i], Out[2i + 1].
#include "sampling.glsl"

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

const uint OP_HAMMERSLEY = 0u;
const uint OP_BASIS = 1u;
const uint OP_TO_WORLD = 2u;
const uint OP_COSINE = 3u;
const uint OP_GGX_HALF = 4u;
const uint OP_VNDF = 5u;
const uint OP_VNDF_PDF = 6u;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    Row r = in_.rows[i];
    vec4 x = vec4(0.0);
    vec4 y = vec4(0.0);
    switch (r.head.x) {
    case OP_HAMMERSLEY:
        // head.y: i, head.z: n
        x.x = radical_inverse_vdc(r.head.y);
        x.yz = hammersley(r.head.y, r.head.z);
        break;
    case OP_BASIS: {
        vec3 t, b;
        orthonormal_basis(r.a.xyz, t, b);
        x.xyz = t;
        y.xyz = b;
        break;
    }
    case OP_TO_WORLD:
        x.xyz = to_world(r.a.xyz, r.b.xyz);
        break;
    case OP_COSINE:
        x.xyz = sample_cosine_hemisphere(r.a.xy);
        break;
    case OP_GGX_HALF:
        x.xyz = sample_ggx_half(r.a.xy, r.a.z);
        break;
    case OP_VNDF: {
        // a: u, alpha; b: V (local frame)
        vec3 h = sample_ggx_vndf(r.b.xyz, r.a.xy, r.a.z);
        x.xyz = h;
        y.x = pdf_ggx_vndf(r.b.xyz, h, r.a.z);
        y.y = pdf_ggx_vndf_reflected(r.b.xyz, h, r.a.z);
        y.z = pdf_ggx_vndf(r.b.z, h.z, dot(r.b.xyz, h), r.a.z);
        break;
    }
    case OP_VNDF_PDF:
        // a: N.V, N.H, V.H, alpha; b: V; c: H (local frame)
        x.x = pdf_ggx_vndf(r.a.x, r.a.y, r.a.z, r.a.w);
        x.y = pdf_ggx_vndf(r.b.xyz, r.c.xyz, r.a.w);
        x.z = pdf_ggx_vndf_reflected(r.b.xyz, r.c.xyz, r.a.w);
        break;
    default:
        x = vec4(-1.0);
        break;
    }
    out_.v[2u * i] = x;
    out_.v[2u * i + 1u] = y;
}
