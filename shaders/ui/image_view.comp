#version 460
// The viewer's image picker: any graph image (colour, depth, MSAA, arrays, HDR) as a
// display-encoded rgba8 image. See himalaya/passes/ui/image_view.py for the mappings.
// SAMPLES (1, 2, 4, 8) and LAYERED (0, 1) pick the sampler type the bound view needs:
// the executor's view of a layered image is a 2D array, of an MSAA image multisampled.
// SOURCE_DEPTH (0, 1) is the structural source_kind; every knob comes raw in u_params,
// and what the pass's display_mode() resolves on the CPU is resolved here.
#include "color.glsl"
#include "frame.glsl"

#ifndef SAMPLES
#define SAMPLES 1
#endif
#ifndef LAYERED
#define LAYERED 0
#endif
#ifndef SOURCE_DEPTH
#define SOURCE_DEPTH 0
#endif
// the pass defines it from BAR_GREY in image_view.py; the default is for other compiles
#ifndef BAR_GREY
#define BAR_GREY 0.08
#endif

layout(local_size_x = 8, local_size_y = 8) in;
#if SAMPLES > 1 && LAYERED
layout(set = 2, binding = 0) uniform sampler2DMSArray u_source;
#elif SAMPLES > 1
layout(set = 2, binding = 0) uniform sampler2DMS u_source;
#elif LAYERED
layout(set = 2, binding = 0) uniform sampler2DArray u_source;
#else
layout(set = 2, binding = 0) uniform sampler2D u_source;
#endif
layout(set = 2, binding = 1, rgba8) uniform writeonly image2D u_out;

#include "params/image_view.glsl"

const vec4 MAGENTA = vec4(1.0, 0.0, 1.0, 1.0);

// What u_params.mode and depth_scale resolve to (display_mode() in image_view.py).
const uint SHOW_RGB = 0u;
const uint SHOW_R = 1u;  // .. SHOW_R + 3: r, g, b, a as grey
const uint SHOW_NORMAL = 5u;
const uint SHOW_DEPTH_LOG = 6u;
const uint SHOW_DEPTH_LINEAR = 7u;

uint display_mode() {
    uint mode = u_params.mode;
    if (mode == IMAGE_VIEW_MODE_AUTO) {
#if SOURCE_DEPTH
        mode = IMAGE_VIEW_MODE_DEPTH;
#else
        mode = u_params.source_channels == 1 ? IMAGE_VIEW_MODE_R : IMAGE_VIEW_MODE_RGB;
#endif
    }
    switch (mode) {
        case IMAGE_VIEW_MODE_R: return SHOW_R;
        case IMAGE_VIEW_MODE_G: return SHOW_R + 1u;
        case IMAGE_VIEW_MODE_B: return SHOW_R + 2u;
        case IMAGE_VIEW_MODE_A: return SHOW_R + 3u;
        case IMAGE_VIEW_MODE_NORMAL: return SHOW_NORMAL;
        case IMAGE_VIEW_MODE_DEPTH: break;
        default: return SHOW_RGB;
    }
    uint scale = u_params.depth_scale;
    if (scale == IMAGE_VIEW_DEPTH_SCALE_AUTO) {
        // shadow cascades (arrays) are orthographic: already linear in distance
        scale = LAYERED != 0 ? IMAGE_VIEW_DEPTH_SCALE_LINEAR : IMAGE_VIEW_DEPTH_SCALE_LOG;
    }
    return scale == IMAGE_VIEW_DEPTH_SCALE_LOG ? SHOW_DEPTH_LOG : SHOW_DEPTH_LINEAR;
}

// The channels (bit 0 = r) whose NaN/Inf turns the pixel magenta: the ones displayed.
uint checked_channels(uint mode) {
    if (mode >= SHOW_R && mode < SHOW_NORMAL) return 1u << (mode - SHOW_R);
    if (mode >= SHOW_DEPTH_LOG) return 1u;
    // the channels the format has: the others read as 0 or 1 (depth formats: only R)
    uint channels = SOURCE_DEPTH != 0 ? 1u : uint(clamp(u_params.source_channels, 1, 4));
    return (1u << channels) - 1u;
}

// set once at the top of main(): uniform across the dispatch, read by the helpers below
uint g_mode;
uint g_check;

// NaN or +-Inf, from the bits: immune to any compiler's assumptions about float compares.
bvec4 nonfinite(vec4 v) {
    uvec4 e = floatBitsToUint(v) & 0x7f800000u;
    return equal(e, uvec4(0x7f800000u));
}

// NaN/Inf in a channel that g_check names
bool bad_texel(vec4 v) {
    uvec4 bits = uvec4(nonfinite(v)) * uvec4(1u, 2u, 4u, 8u);
    return ((bits.x | bits.y | bits.z | bits.w) & g_check) != 0u;
}

int source_layers() {
#if LAYERED && SAMPLES > 1
    return textureSize(u_source).z;
#elif LAYERED
    return textureSize(u_source, 0).z;
#else
    return 1;
#endif
}

ivec2 source_size() {
#if SAMPLES > 1
    return textureSize(u_source).xy;
#else
    return textureSize(u_source, 0).xy;
#endif
}

vec4 fetch(ivec2 t, int layer, int s) {
#if SAMPLES > 1 && LAYERED
    return texelFetch(u_source, ivec3(t, layer), s);
#elif SAMPLES > 1
    return texelFetch(u_source, t, s);
#elif LAYERED
    return texelFetch(u_source, ivec3(t, layer), 0);
#else
    return texelFetch(u_source, t, 0);
#endif
}

// One texel (averaged over MSAA samples, or one sample). `bad`: a checked channel of
// some sample was NaN/Inf; checked per sample so a huge finite sum is no false alarm.
vec4 load_texel(ivec2 t, int layer, out bool bad) {
    bad = false;
#if SAMPLES > 1
    if (u_params.sample_ >= 0) {
        vec4 v = fetch(t, layer, min(u_params.sample_, SAMPLES - 1));
        bad = bad_texel(v);
        return v;
    }
    vec4 sum = vec4(0.0);
    for (int s = 0; s < SAMPLES; ++s) {
        vec4 v = fetch(t, layer, s);
        bad = bad || bad_texel(v);
        sum += v / float(SAMPLES);  // divide first: a sum of huge values stays finite
    }
    return sum;
#else
    vec4 v = fetch(t, layer, 0);
    bad = bad_texel(v);
    return v;
#endif
}

// Display-encoded colour of a source value (finite in the checked channels).
vec3 display(vec4 v) {
    // unchecked channels (absent from the format) must not make the output NaN either
    v = mix(v, vec4(0.0), nonfinite(v));
    if (g_mode == SHOW_NORMAL) {  // the normal-map convention, written as code values
        return clamp(v.xyz * 0.5 + 0.5, 0.0, 1.0);
    }
    if (g_mode >= SHOW_DEPTH_LOG) {  // reverse-Z depth as a grey ramp of code values
        float d = max(v.r, 0.0);
        // black at lo, white at hi; the log ramp is in log2(depth): 10^-decades .. 1
        bool log_ramp = g_mode == SHOW_DEPTH_LOG;
        float lo = log_ramp ? -u_params.depth_decades * 3.321928094887362
                            : u_params.depth_range.x;
        float hi = log_ramp ? 0.0 : u_params.depth_range.y;
        // a zero-width range would divide by zero: make it a step at lo
        float width = hi != lo ? hi - lo : 1e-30;
        // depth 0 (nothing drawn / infinitely far) is log2 = -inf: clamp to the smallest
        // normal float, far below any ramp
        float x = log_ramp ? log2(max(d, 1.17549435e-38)) : d;
        return vec3(clamp((x - lo) / width, 0.0, 1.0));
    }
    vec3 c = g_mode == SHOW_RGB ? v.rgb : vec3(v[g_mode - SHOW_R]);
    c = max(c, vec3(0.0));
    if (u_params.source_encoded != 0u) {  // shown as it is: no exposure, no sRGB encoding
        return min(c, vec3(1.0));
    }
    float s = exp2(u_params.exposure) * (u_params.metered != 0u ? g_frame.exposure : 1.0);
    // linear_to_srgb clamps to [0, 1]; an overflow of c * s to +Inf clamps to 1, and
    // c * s cannot be NaN: c is finite and s positive
    return linear_to_srgb(c * s);
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 out_size = imageSize(u_out);
    if (any(greaterThanEqual(p, out_size))) return;

    g_mode = display_mode();
    g_check = checked_channels(g_mode);
    ivec2 size = source_size();
    int layers = source_layers();
    // the content: one layer, or every layer in a near-square grid of cells
    int cols = 1, rows = 1;
    int layer = clamp(u_params.layer, 0, layers - 1);
    if (u_params.layer < 0 && layers > 1) {
        cols = int(ceil(sqrt(float(layers))));
        rows = (layers + cols - 1) / cols;
    }
    vec2 content = vec2(size * ivec2(cols, rows));
    vec2 o = vec2(out_size);
    // content coordinate (in source texels) under this output pixel's centre
    vec2 c;
    if (u_params.letterbox != 0u) {
        float k = min(o.x / content.x, o.y / content.y);
        vec2 offset = 0.5 * (o - content * k);
        c = (vec2(p) + 0.5 - offset) / k;
    } else {
        c = (vec2(p) + 0.5) / o * content;
    }
    vec4 result = vec4(vec3(BAR_GREY), 1.0);
    if (all(greaterThanEqual(c, vec2(0.0))) && all(lessThan(c, content))) {
        ivec2 cell = min(ivec2(c) / size, ivec2(cols, rows) - 1);
        if (cols * rows > 1) layer = cell.y * cols + cell.x;
        if (layer < layers) {
            ivec2 t = clamp(ivec2(c) - cell * size, ivec2(0), size - 1);
            bool bad;
            vec4 v = load_texel(t, layer, bad);
            result = bad ? MAGENTA : vec4(display(v), 1.0);
        }
    }
    imageStore(u_out, p, result);
}
