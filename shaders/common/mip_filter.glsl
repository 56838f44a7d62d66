// Filters of image pyramids (bloom, blurred mip chains): the 13-tap downsample and the
// 3x3 tent upsample of Jimenez's "Next Generation Post Processing in Call of Duty:
// Advanced Warfare" (SIGGRAPH 2014), with the partial Karis average against fireflies.
#ifndef MIP_FILTER_GLSL
#define MIP_FILTER_GLSL

#include "color.glsl"

// the largest finite half float: what an rgba16f target can hold
#define MIP_FILTER_HDR_MAX 65504.0

// color.glsl's sanitize on all four channels: what a filter can sum safely (NaN and
// negative values 0, +Inf and anything past the half-float range MIP_FILTER_HDR_MAX).
vec4 hdr_sanitize(vec4 c) {
    return vec4(sanitize(c.rgb), sanitize(vec3(c.a)).x);
}

// Karis's weight 1 / (1 + luminance): a box holding one very bright texel counts for
// little, so an isolated firefly does not bloom into a disc. For sanitized colours it
// lies in [1 / (1 + MIP_FILTER_HDR_MAX), 1].
float karis_weight(vec3 c) {
    return 1.0 / (1.0 + luminance(c));
}

// One output texel of the half-size mip from `src` (a view whose mip 0 is the source
// level). uv: the output texel's centre; texel: 1 / source size. The 13 bilinear taps
// form five overlapping 2x2-texel boxes: the centre one weighs 1/2, the four corner ones
// 1/8 each. With `karis`, each box is weighted by karis_weight of its average instead.
vec4 downsample_13(sampler2D src, vec2 uv, vec2 texel, bool karis) {
    vec4 a = hdr_sanitize(textureLod(src, uv + texel * vec2(-2.0, -2.0), 0.0));
    vec4 b = hdr_sanitize(textureLod(src, uv + texel * vec2( 0.0, -2.0), 0.0));
    vec4 c = hdr_sanitize(textureLod(src, uv + texel * vec2( 2.0, -2.0), 0.0));
    vec4 d = hdr_sanitize(textureLod(src, uv + texel * vec2(-1.0, -1.0), 0.0));
    vec4 e = hdr_sanitize(textureLod(src, uv + texel * vec2( 1.0, -1.0), 0.0));
    vec4 f = hdr_sanitize(textureLod(src, uv + texel * vec2(-2.0,  0.0), 0.0));
    vec4 g = hdr_sanitize(textureLod(src, uv, 0.0));
    vec4 h = hdr_sanitize(textureLod(src, uv + texel * vec2( 2.0,  0.0), 0.0));
    vec4 i = hdr_sanitize(textureLod(src, uv + texel * vec2(-1.0,  1.0), 0.0));
    vec4 j = hdr_sanitize(textureLod(src, uv + texel * vec2( 1.0,  1.0), 0.0));
    vec4 k = hdr_sanitize(textureLod(src, uv + texel * vec2(-2.0,  2.0), 0.0));
    vec4 l = hdr_sanitize(textureLod(src, uv + texel * vec2( 0.0,  2.0), 0.0));
    vec4 m = hdr_sanitize(textureLod(src, uv + texel * vec2( 2.0,  2.0), 0.0));
    vec4 boxes[5] = vec4[5](
        (d + e + i + j) * 0.25,
        (a + b + f + g) * 0.25,
        (b + c + g + h) * 0.25,
        (f + g + k + l) * 0.25,
        (g + h + l + m) * 0.25);
    float weights[5] = float[5](0.5, 0.125, 0.125, 0.125, 0.125);
    vec4 sum = vec4(0.0);
    float total = 0.0;
    for (int n = 0; n < 5; ++n) {
        float w = weights[n] * (karis ? karis_weight(boxes[n].rgb) : 1.0);
        sum += boxes[n] * w;
        total += w;
    }
    // total >= 0.5 / (1 + MIP_FILTER_HDR_MAX) > 0: never a division by zero
    return min(sum / total, vec4(MIP_FILTER_HDR_MAX));
}

// The 3x3 tent (1 2 1 / 2 4 2 / 1 2 1, over 16) around uv in `src`, its taps `radius`
// source texels apart.
vec4 upsample_tent(sampler2D src, vec2 uv, vec2 texel, float radius) {
    vec2 o = texel * radius;
    vec4 s = hdr_sanitize(textureLod(src, uv, 0.0)) * 4.0;
    s += (hdr_sanitize(textureLod(src, uv + vec2(-o.x, 0.0), 0.0))
          + hdr_sanitize(textureLod(src, uv + vec2(o.x, 0.0), 0.0))
          + hdr_sanitize(textureLod(src, uv + vec2(0.0, -o.y), 0.0))
          + hdr_sanitize(textureLod(src, uv + vec2(0.0, o.y), 0.0))) * 2.0;
    s += hdr_sanitize(textureLod(src, uv - o, 0.0))
         + hdr_sanitize(textureLod(src, uv + o, 0.0))
         + hdr_sanitize(textureLod(src, uv + vec2(-o.x, o.y), 0.0))
         + hdr_sanitize(textureLod(src, uv + vec2(o.x, -o.y), 0.0));
    return s * (1.0 / 16.0);
}

#endif
