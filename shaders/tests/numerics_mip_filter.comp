#version 460
// tests/numerics harness for mip_filter.glsl: head.x 0: Out[2i] = hdr_sanitize(a);
// 1: Out[2i].x = karis_weight(hdr_sanitize(a).rgb).
#include "mip_filter.glsl"

layout(local_size_x = 64) in;

struct Row {
    uvec4 head;
    vec4 a;
    vec4 b;
    vec4 c;
    vec4 d;
};
layout(set = 2, binding = 0, std430) readonly buffer In { Row rows[]; } in_;
layout(set = 2, binding = 1, std430) writeonly buffer Out { vec4 v[]; } out_;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    Row r = in_.rows[i];
    vec4 x = vec4(0.0);
    if (r.head.x == 0u) {
        x = hdr_sanitize(r.a);
    } else {
        x.x = karis_weight(hdr_sanitize(r.a).rgb);
    }
    out_.v[2u * i] = x;
    out_.v[2u * i + 1u] = vec4(0.0);
}
