#version 460
// A shadow ray that reached its light unblocked.
#extension GL_EXT_ray_tracing : require

layout(location = 1) rayPayloadInEXT uint visible;

void main() { visible = 1u; }
