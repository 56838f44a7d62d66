#version 460
// tests/numerics harness for punctual.glsl: row i evaluates punctual_irradiance with
// type head.y, light position a.xyz and range a.w, direction b.xyz, cone cosines c.xy,
// grey radiant c.z, at the point d.xyz; Out[2i] = (E, distance), Out[2i + 1] = (L, 0).
#include "punctual.glsl"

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
    vec3 L;
    float dist;
    vec3 E = punctual_irradiance(r.head.y, r.a.xyz, r.a.w, r.b.xyz, r.c.xy, vec3(r.c.z),
                                 r.d.xyz, L, dist);
    out_.v[2u * i] = vec4(E, dist);
    out_.v[2u * i + 1u] = vec4(L, 0.0);
}
