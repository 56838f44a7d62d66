#version 460
// tests/ibl/test_prefilter_lobe.py: the raster path's own image-based specular lookup
// (image_based_light of lighting.glsl, reading the GlobalUBO's prefiltered cube and mip
// count) for rows of (R, perceptual roughness). The surface is chosen so that the
// lookup is all that is left: a white metal (f0 = 1, no diffuse), seen along its normal
// (N = V = R), with (A, B) = (1, 0), no compensation and no occlusion, so the result is
// the prefiltered texel times the environment intensity.
#extension GL_EXT_nonuniform_qualifier : require
#include "lighting.glsl"

layout(local_size_x = 64) in;

struct Row {
    uvec4 head;  // unused
    vec4 a;      // xyz: R (unit), w: perceptual roughness
    vec4 b;
    vec4 c;
    vec4 d;
};
layout(set = 2, binding = 0, std430) readonly buffer In { Row rows[]; } in_;
layout(set = 2, binding = 1, std430) writeonly buffer Out { vec4 v[]; } out_;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= in_.rows.length()) return;
    Row r = in_.rows[i];
    Surface s;
    s.base_color = vec3(1.0);
    s.alpha = 1.0;
    s.metallic = 1.0;
    s.roughness = r.a.w;
    s.occlusion = 1.0;
    s.emissive = vec3(0.0);
    s.normal = r.a.xyz;
    vec3 light = image_based_light(s, r.a.xyz, vec2(1.0, 0.0), vec3(1.0));
    out_.v[2u * i] = vec4(light, 0.0);
    out_.v[2u * i + 1u] = vec4(0.0);
}
