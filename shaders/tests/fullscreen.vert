#version 460
// One triangle covering the viewport, from gl_VertexIndex alone (no vertex input).

layout(push_constant) uniform Push {
    vec4 color;
    float depth;
} pc;

void main() {
    vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    gl_Position = vec4(uv * 2.0 - 1.0, pc.depth, 1.0);
}
