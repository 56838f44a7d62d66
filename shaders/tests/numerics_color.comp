#version 460
// tests/numerics harness for color.glsl: row i calls the function chosen by head.x on
// the row's arguments and writes its result to Out[2i] (Out[2i + 1] stays 0).
#include "color.glsl"

layout(local_size_x = 64) in;

struct Row {
    uvec4 head;  // x: op
    vec4 a;
    vec4 b;
    vec4 c;
    vec4 d;
};
layout(set = 2, binding = 0, std430) readonly buffer In { Row rows[]; } in_;
layout(set = 2, binding = 1, std430) writeonly buffer Out { vec4 v[]; } out_;

const uint OP_SRGB = 0u;
const uint OP_ACES = 1u;
const uint OP_SANITIZE = 2u;
const uint OP_LUMINANCE = 3u;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    vec3 c = in_.rows[i].a.xyz;
    vec4 x = vec4(0.0);
    switch (in_.rows[i].head.x) {
    case OP_SRGB:
        x.xyz = linear_to_srgb(c);
        break;
    case OP_ACES:
        x.xyz = aces_fitted(c);
        break;
    case OP_SANITIZE:
        x.xyz = sanitize(c);
        break;
    case OP_LUMINANCE:
        x.x = luminance(c);
        break;
    default:
        x = vec4(-1.0);
        break;
    }
    out_.v[2u * i] = x;
    out_.v[2u * i + 1u] = vec4(0.0);
}
