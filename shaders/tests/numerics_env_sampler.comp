#version 460
// tests/pt/test_env_sampler_gpu.py: the path tracer's own environment sampler
// (pt_lights.glsl) over rows of the numerics harness layout. It reads the environment
// table at set 0 and the equirect at set 1, bound as the path tracer binds them; the
// rest of the path tracer (TLAS, emitters, frame data) is declared but never read.
#extension GL_EXT_nonuniform_qualifier : require
#include "../pt/pt_lights.glsl"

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

const uint OP_SAMPLE = 0u;  // a.xy: u -> x: (direction, pdf), y.x: env_pdf(direction)
const uint OP_PDF = 1u;     // a.xyz: direction -> x.x: env_pdf(direction)

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    Row r = in_.rows[i];
    vec4 x = vec4(0.0);
    vec4 y = vec4(0.0);
    switch (r.head.x) {
    case OP_SAMPLE: {
        float pdf;
        vec3 d = sample_env(r.a.xy, pdf);
        x = vec4(d, pdf);
        y.x = env_pdf(d);
        break;
    }
    case OP_PDF:
        x.x = env_pdf(r.a.xyz);
        break;
    default:
        x = vec4(-1.0);
        break;
    }
    out_.v[2u * i] = x;
    out_.v[2u * i + 1u] = y;
}
