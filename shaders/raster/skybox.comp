#version 460
// The environment where nothing was drawn (reverse-Z depth 0 = the far plane).
#extension GL_EXT_nonuniform_qualifier : require
#include "color.glsl"
#include "frame.glsl"
#include "scene.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_depth;
layout(set = 2, binding = 1, rgba16f) uniform image2D u_color;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_color);
    if (any(greaterThanEqual(p, size))) return;
    if (texelFetch(u_depth, p, 0).r > 0.0) return;
    vec2 ndc = (vec2(p) + 0.5) / vec2(size) * 2.0 - 1.0;
    // a point on the far plane of the inverse projection; w -> 0 at infinity is fine
    vec4 view_dir = g_frame.inv_proj * vec4(ndc, 1e-6, 1.0);
    vec3 dir = normalize(mat3(g_frame.inv_view) * (view_dir.xyz / view_dir.w));
    vec3 sky = textureLod(bindless_cubemaps[nonuniformEXT(g_frame.env_cubemap)], dir, 0.0).rgb;
    imageStore(u_color, p, vec4(sanitize(sky * g_frame.env_intensity), 1.0));
}
