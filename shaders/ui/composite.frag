#version 460
// Straight copy of the background (nearest sampler): the UI is blended over it afterwards.
layout(set = 2, binding = 0) uniform sampler2D u_background;

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

void main() {
    o_color = textureLod(u_background, v_uv, 0.0);
}
