#version 460
// Writes the push-constant color to two attachments.

layout(push_constant) uniform Push {
    vec4 color;
    float depth;
} pc;

layout(location = 0) out vec4 out_color0;
layout(location = 1) out vec4 out_color1;

void main() {
    out_color0 = pc.color;
    out_color1 = pc.color;
}
