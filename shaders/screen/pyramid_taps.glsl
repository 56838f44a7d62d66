// Where the depth pyramid's surface lies between its texel centres: the four texels
// around uv on a level, as inverse depths (of the harmonic-mean channel g, which on mip 0
// is the depth itself), with uv's bilinear weights between them. For a plane seen in
// perspective 1 / depth is affine on screen, so interpolating it puts a point on the
// plane wherever uv falls (GTAO's horizon samples, contact shadows' steps).
#ifndef HIMALAYA_PYRAMID_TAPS_GLSL
#define HIMALAYA_PYRAMID_TAPS_GLSL

#include "view_depth.glsl"

struct PyramidTaps {
    vec4 inverse;  // 1 / depth at the texels (x0 y0, x1 y0, x0 y1, x1 y1)
    vec2 f;        // uv's place between them
};

// False outside the level's texel centres (the screen's edge), where there is nothing to
// interpolate between.
bool pyramid_taps(sampler2D pyramid, vec2 uv, int mip, out PyramidTaps taps) {
    // a level's size from mip 0's: textureSize with a lod that differs between
    // invocations came back wrong on lavapipe (llvmpipe 15)
    ivec2 size = max(textureSize(pyramid, 0) >> mip, ivec2(1));
    vec2 texel = uv * vec2(size) - 0.5;
    taps.inverse = vec4(0.0);
    taps.f = vec2(0.0);
    if (any(lessThan(texel, vec2(0.0))) || any(greaterThan(texel, vec2(size - 1)))) {
        return false;
    }
    ivec2 hi = size - 1;
    ivec2 base = min(ivec2(floor(texel)), max(hi - 1, ivec2(0)));
    taps.f = texel - vec2(base);
    taps.inverse = 1.0 / vec4(texelFetch(pyramid, base, mip).g,
                              texelFetch(pyramid, min(base + ivec2(1, 0), hi), mip).g,
                              texelFetch(pyramid, min(base + ivec2(0, 1), hi), mip).g,
                              texelFetch(pyramid, min(base + ivec2(1, 1), hi), mip).g);
    return true;
}

// the depth the taps give at their uv
float tapped_depth(PyramidTaps taps) {
    vec4 i = taps.inverse;
    float inverse = mix(mix(i.x, i.y, taps.f.x), mix(i.z, i.w, taps.f.x), taps.f.y);
    return min(1.0 / max(inverse, 1e-30), BACKGROUND_DEPTH);
}

#endif
