#version 460
// Dear ImGui vertices (ImDrawVert: pos float2, uv float2, col rgba8 UNORM = 20 bytes; the
// layout is checked against imgui_overlay.VERTEX_DTYPE in tests/viewer). Positions are in
// display coordinates; an orthographic scale and translation map them to clip space.
layout(location = 0) in vec2 a_pos;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec4 a_color;  // display-encoded (not linear), like the target

layout(location = 0) out vec2 v_uv;
layout(location = 1) out vec4 v_color;

layout(push_constant) uniform Push {
    vec2 scale;           // 2 / display size
    vec2 translate;       // -1 - display position * scale
    uint texture_index;   // ImTextureID = index into the bindless texture table
} pc;

void main() {
    v_uv = a_uv;
    v_color = a_color;
    gl_Position = vec4(a_pos * pc.scale + pc.translate, 0.0, 1.0);
}
