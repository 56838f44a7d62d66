#version 460
#extension GL_EXT_ray_tracing : require
#include "pt_payload.glsl"

layout(location = 0) rayPayloadInEXT PathHit hit;

void main() { hit.t = -1.0; }
