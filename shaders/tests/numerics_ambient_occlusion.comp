#version 460
// tests/numerics harness for ambient_occlusion.glsl: row i calls the function chosen by
// head.x on the row's arguments and writes up to two vec4 results to Out[2i], Out[2i + 1].
#include "ambient_occlusion.glsl"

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

const uint OP_SLICE = 0u;         // a = (h_minus, h_plus, n); x = (visibility, open,
                                  // arc(h_plus), arc(h_minus)), y = (bent, n -+ pi/2)
const uint OP_MULTIBOUNCE = 1u;   // a.x = visibility, b.xyz = albedo
const uint OP_CAP = 2u;           // a = (cos_a, cos_b, cos_d)
const uint OP_SPEC_CONE = 3u;     // a.x = alpha
const uint OP_SPEC_OCC = 4u;      // a = (bent, visibility), b = (R, alpha)
const uint OP_ACOS = 5u;          // a.x: the platform's acos, which cap_intersection uses
const uint OP_SPEC_VIS = 6u;      // a = (bent, visibility), b = (R, alpha), c = N

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    Row r = in_.rows[i];
    vec4 x = vec4(0.0);
    vec4 y = vec4(0.0);
    switch (r.head.x) {
    case OP_SLICE:
        x = vec4(gtao_slice_visibility(r.a.x, r.a.y, r.a.z), gtao_slice_open(r.a.z),
                 gtao_arc(r.a.y, r.a.z), gtao_arc(r.a.x, r.a.z));
        y.xy = gtao_slice_bent(r.a.x, r.a.y, r.a.z);
        y.zw = vec2(r.a.z - AO_HALF_PI, r.a.z + AO_HALF_PI);  // gtao.comp's horizon clamps
        break;
    case OP_MULTIBOUNCE:
        x.xyz = gtao_multibounce(r.a.x, r.b.xyz);
        break;
    case OP_CAP:
        x.x = cap_intersection(r.a.x, r.a.y, r.a.z);
        break;
    case OP_SPEC_CONE:
        x.x = specular_cone_cos(r.a.x);
        break;
    case OP_SPEC_OCC:
        x.x = gtao_specular_occlusion(r.a.xyz, r.a.w, r.b.xyz, r.b.w);
        break;
    case OP_SPEC_VIS:
        x.x = gtao_specular_visibility(r.c.xyz, r.a.xyz, r.a.w, r.b.xyz, r.b.w);
        x.y = gtao_specular_occlusion(r.a.xyz, r.a.w, r.b.xyz, r.b.w);
        x.z = gtao_specular_occlusion(r.c.xyz, 1.0, r.b.xyz, r.b.w);
        break;
    case OP_ACOS:
        x.x = acos(r.a.x);
        break;
    default:
        x = vec4(-1.0);
        break;
    }
    out_.v[2u * i] = x;
    out_.v[2u * i + 1u] = y;
}
