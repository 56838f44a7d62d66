#version 460
layout(location = 0) in vec3 v_color;
layout(location = 0) out vec4 o_color;

layout(push_constant) uniform Push {
    float intensity;  // linear radiance scale
} pc;

void main() { o_color = vec4(v_color * pc.intensity, 1.0); }
