#version 460
// Vertex-input path: a 2D position per vertex from a vertex buffer.

layout(location = 0) in vec2 position;

void main() {
    gl_Position = vec4(position, 0.5, 1.0);
}
