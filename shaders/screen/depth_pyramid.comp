#version 460
// One level of the depth pyramid: LINEARIZE turns the resolved reverse-Z depth into view
// depth in metres (mip 0, both channels); REDUCE covers the texels of the level above
// that this texel covers (2x2, or up to 3x3 where the level above has an odd size, so that
// none is left out) and keeps in r the nearest of their depths (for ray marches that must
// not step over an occluder) and in g their harmonic mean: 1 / depth is affine on screen
// for a plane seen in perspective, so a plane's mean sits exactly on the plane at the
// texel's centre (what GTAO's far samples read).
#include "view_depth.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0) uniform sampler2D u_depth;
layout(set = 2, binding = 1) uniform sampler2D u_src;
layout(set = 2, binding = 2, rg32f) uniform writeonly image2D u_dst;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_dst);
    if (any(greaterThanEqual(p, size))) return;
#ifdef LINEARIZE
    float z = texelFetch(u_depth, p, 0).r;
    vec2 ndc = (vec2(p) + 0.5) / vec2(size) * 2.0 - 1.0;
    float d = linear_depth(ndc, z);
    vec2 result = vec2(d);
#else
    ivec2 src_size = textureSize(u_src, 0);
    ivec2 base = p * 2;
    // the last texel of this level also takes the odd row/column left over above it
    ivec2 extra = ivec2(equal(p, size - 1)) * (src_size - 2 * size);
    ivec2 last = min(base + 1 + max(extra, ivec2(0)), src_size - 1);
    float nearest = BACKGROUND_DEPTH;
    float inverse_sum = 0.0;
    float count = 0.0;
    for (int y = base.y; y <= last.y; ++y) {
        for (int x = base.x; x <= last.x; ++x) {
            vec2 t = texelFetch(u_src, ivec2(x, y), 0).rg;
            nearest = min(nearest, t.r);
            inverse_sum += 1.0 / t.g;
            count += 1.0;
        }
    }
    vec2 result = vec2(nearest, min(count / inverse_sum, BACKGROUND_DEPTH));
#endif
    imageStore(u_dst, p, vec4(result, 0.0, 0.0));
}
