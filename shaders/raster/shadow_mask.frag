#version 460
// Shadow casting of alpha-masked surfaces: depth only, cut-out texels discarded.
#extension GL_EXT_nonuniform_qualifier : require
#include "material.glsl"

layout(location = 3) in vec2 v_uv0;
layout(location = 4) in vec2 v_uv1;
layout(location = 5) in vec4 v_color;
layout(location = 6) flat in uint v_material;

void main() {
    if (alpha_rejected(v_material, v_uv0, v_uv1, v_color)) discard;
}
