#version 460
// Vertex colour times the draw command's texture; straight alpha, blended by the pipeline
// (src * a + dst * (1 - a)) in display-encoded values, as Dear ImGui expects.
#extension GL_EXT_nonuniform_qualifier : require

layout(set = 1, binding = 0) uniform sampler2D bindless_textures[];

layout(location = 0) in vec2 v_uv;
layout(location = 1) in vec4 v_color;
layout(location = 0) out vec4 o_color;

layout(push_constant) uniform Push {
    vec2 scale;
    vec2 translate;
    uint texture_index;  // the same for the whole draw: dynamically uniform
} pc;

void main() {
    o_color = v_color * texture(bindless_textures[pc.texture_index], v_uv);
}
