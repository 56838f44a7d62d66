// The path tracer's light tables at set 0: environment sampling by luminance x sin(theta)
// and emissive triangles by power (himalaya/scene/light_sampling.py has the references).
#ifndef HIMALAYA_PT_LIGHTS_GLSL
#define HIMALAYA_PT_LIGHTS_GLSL

#include "set0.glsl"

#include "frame.glsl"
#include "pt_common.glsl"
#include "scene.glsl"

// header, then marginal CDF (height + 1), then the conditional CDFs (height x (width + 1))
layout(set = 0, binding = SET0_ENV_TABLE, std430) readonly buffer EnvTable {
    uint width;
    uint height;
    float pdf_scale;  // pdf(w) = luminance(texel) * pdf_scale; 0 for a black environment
    uint texture_index;  // bindless 2D texture of the equirect (rgba32f, nearest)
    float cdf[];
} env_table;

// header, then the power CDF (count + 1), then per triangle v0, v1, v2, radiance (vec4s)
layout(set = 0, binding = SET0_EMITTERS, std430) readonly buffer Emitters {
    uint count;
    float total_power;
    uint cdf_offset;
    uint tri_offset;
    float data[];
} emitters;

vec2 env_uv(vec3 d) {
    float u = 0.5 + atan(d.x, -d.z) * (0.5 * INV_PI);
    float v = acos(clamp(d.y, -1.0, 1.0)) * INV_PI;
    return vec2(fract(u), v);
}

vec3 env_direction(vec2 uv) {
    float phi = 2.0 * PI * (uv.x - 0.5);
    float theta = PI * uv.y;
    float s = sin(theta);
    return vec3(s * sin(phi), cos(theta), -s * cos(phi));
}

ivec2 env_texel(vec2 uv) {
    return ivec2(min(uv * vec2(env_table.width, env_table.height),
                     vec2(env_table.width - 1u, env_table.height - 1u)));
}

vec3 env_radiance(vec3 d) {
    if (env_table.width == 0u) return vec3(0.0);
    ivec2 t = env_texel(env_uv(d));
    return texelFetch(bindless_textures[nonuniformEXT(env_table.texture_index)], t, 0).rgb
        * g_frame.env_intensity;
}

float env_pdf(vec3 d) {
    if (env_table.pdf_scale <= 0.0) return 0.0;
    ivec2 t = env_texel(env_uv(d));
    vec3 L = texelFetch(bindless_textures[nonuniformEXT(env_table.texture_index)], t, 0).rgb;
    return luminance(L) * env_table.pdf_scale;
}

// A direction chosen by luminance x sin(theta); pdf 0 when there is nothing to sample.
vec3 sample_env(vec2 u, out float pdf) {
    pdf = 0.0;
    if (env_table.pdf_scale <= 0.0) return vec3(0.0, 1.0, 0.0);
    uint h = env_table.height;
    uint w = env_table.width;
    uint row;
    CDF_SEARCH(env_table.cdf, 0u, h, u.x, row);
    uint base = h + 1u + row * (w + 1u);
    uint col;
    CDF_SEARCH(env_table.cdf, base, w, u.y, col);
    // uniform inside the texel: the pdf is constant over it in (u, v)
    float r0 = env_table.cdf[row], r1 = env_table.cdf[row + 1u];
    float c0 = env_table.cdf[base + col], c1 = env_table.cdf[base + col + 1u];
    float fu = r1 > r0 ? (u.x - r0) / (r1 - r0) : 0.5;
    float fv = c1 > c0 ? (u.y - c0) / (c1 - c0) : 0.5;
    vec2 uv = vec2((float(col) + clamp(fv, 0.0, 1.0)) / float(w),
                   (float(row) + clamp(fu, 0.0, 1.0)) / float(h));
    vec3 d = env_direction(uv);
    pdf = env_pdf(d);
    return d;
}

vec4 emitter_vec4(uint tri, uint k) {
    uint at = emitters.tri_offset + (tri * 4u + k) * 4u;
    return vec4(emitters.data[at], emitters.data[at + 1u], emitters.data[at + 2u],
                emitters.data[at + 3u]);
}

// A point on an emissive triangle chosen by power: position, normal, radiance, and the
// density per unit area of having chosen it (p(triangle) / area).
bool sample_emitter(vec3 u, out vec3 p, out vec3 n, out vec3 radiance, out float area_pdf) {
    area_pdf = 0.0;
    if (emitters.count == 0u || emitters.total_power <= 0.0) return false;
    uint tri;
    CDF_SEARCH(emitters.data, emitters.cdf_offset, emitters.count, u.x, tri);
    vec3 a = emitter_vec4(tri, 0u).xyz, b = emitter_vec4(tri, 1u).xyz;
    vec3 c = emitter_vec4(tri, 2u).xyz;
    radiance = emitter_vec4(tri, 3u).rgb;
    float su = sqrt(u.y);
    p = a * (1.0 - su) + b * (su * (1.0 - u.z)) + c * (su * u.z);
    vec3 cr = cross(b - a, c - a);
    float area = 0.5 * length(cr);
    if (!(area > 0.0)) return false;
    n = cr / (2.0 * area);
    float p_tri = emitters.data[emitters.cdf_offset + tri + 1u]
                - emitters.data[emitters.cdf_offset + tri];
    area_pdf = p_tri / area;
    return true;
}

// Density per unit area of a point on an emissive surface with emissive factor `factor`:
// the same as sample_emitter's for that triangle (power is luminance x area x pi).
float emitter_area_pdf(vec3 factor) {
    if (emitters.total_power <= 0.0) return 0.0;
    return luminance(factor) * PI / emitters.total_power;
}

#endif
