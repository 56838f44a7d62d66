#version 460
// Test pattern for the RHI tests: exercises set 0 (global UBO), set 1 (bindless
// textures), set 2 (a push-descriptor storage image) and push constants at once.
#extension GL_EXT_nonuniform_qualifier : require

layout(local_size_x = 8, local_size_y = 8) in;

layout(set = 0, binding = 0) uniform GlobalUBO { vec4 tint; } globals;
layout(set = 1, binding = 0) uniform sampler2D textures[];
layout(set = 2, binding = 0, rgba32f) uniform writeonly image2D dst;

layout(push_constant) uniform Push {
    uvec2 size;
    float scale;
    uint texture_index;
} pc;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(p, pc.size))) {
        return;
    }
    vec4 t = texelFetch(textures[nonuniformEXT(pc.texture_index)], ivec2(0), 0);
    imageStore(dst, ivec2(p), vec4(float(p.x) * pc.scale, float(p.y), globals.tint.x, t.b));
}
