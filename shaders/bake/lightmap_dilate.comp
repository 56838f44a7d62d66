#version 460
// Fills the texels that hold no light of their own (gutters between charts, texels
// inside geometry) from the nearest ones that do, so bilinear lookups at chart edges and
// mip levels never pull in black. A valid texel is copied; any other takes the mean of
// the valid texels on the nearest square ring around it that has one, up to `radius`
// rings out; beyond that it stays zero. Its alpha is 0: no samples of its own.
#include "lightmap_pages.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0, rgba32f) uniform readonly LM_IMAGE u_position;
layout(set = 2, binding = 1, rgba32f) uniform readonly LM_IMAGE u_backface;
layout(set = 2, binding = 2, rgba32f) uniform readonly LM_IMAGE u_irradiance;
layout(set = 2, binding = 3, rgba32f) uniform readonly LM_IMAGE u_sh_r;
layout(set = 2, binding = 4, rgba32f) uniform readonly LM_IMAGE u_sh_g;
layout(set = 2, binding = 5, rgba32f) uniform readonly LM_IMAGE u_sh_b;
layout(set = 2, binding = 6, rgba32f) uniform writeonly LM_IMAGE u_irradiance_out;
layout(set = 2, binding = 7, rgba32f) uniform writeonly LM_IMAGE u_sh_r_out;
layout(set = 2, binding = 8, rgba32f) uniform writeonly LM_IMAGE u_sh_g_out;
layout(set = 2, binding = 9, rgba32f) uniform writeonly LM_IMAGE u_sh_b_out;

#include "params/lightmap_dilate.glsl"

bool valid(ivec2 p, int page) {
    return imageLoad(u_position, LM_TEXEL(p, page)).w > 0.0
        && imageLoad(u_backface, LM_TEXEL(p, page)).g > 0.5
        && imageLoad(u_irradiance, LM_TEXEL(p, page)).a > 0.0;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    int page = int(gl_GlobalInvocationID.z);
    ivec2 size = imageSize(u_irradiance_out).xy;
    if (any(greaterThanEqual(p, size))) return;
    if (valid(p, page)) {
        imageStore(u_irradiance_out, LM_TEXEL(p, page), imageLoad(u_irradiance, LM_TEXEL(p, page)));
        imageStore(u_sh_r_out, LM_TEXEL(p, page), imageLoad(u_sh_r, LM_TEXEL(p, page)));
        imageStore(u_sh_g_out, LM_TEXEL(p, page), imageLoad(u_sh_g, LM_TEXEL(p, page)));
        imageStore(u_sh_b_out, LM_TEXEL(p, page), imageLoad(u_sh_b, LM_TEXEL(p, page)));
        return;
    }
    vec4 e = vec4(0.0), r = vec4(0.0), g = vec4(0.0), b = vec4(0.0);
    float count = 0.0;
    for (int ring = 1; ring <= u_params.radius && count == 0.0; ++ring) {
        for (int dy = -ring; dy <= ring; ++dy) {
            for (int dx = -ring; dx <= ring; ++dx) {
                if (max(abs(dx), abs(dy)) != ring) continue;  // the ring's border only
                ivec2 q = p + ivec2(dx, dy);
                if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
                if (!valid(q, page)) continue;
                e += imageLoad(u_irradiance, LM_TEXEL(q, page));
                r += imageLoad(u_sh_r, LM_TEXEL(q, page));
                g += imageLoad(u_sh_g, LM_TEXEL(q, page));
                b += imageLoad(u_sh_b, LM_TEXEL(q, page));
                count += 1.0;
            }
        }
    }
    float k = count > 0.0 ? 1.0 / count : 0.0;
    imageStore(u_irradiance_out, LM_TEXEL(p, page), vec4(e.rgb * k, 0.0));
    imageStore(u_sh_r_out, LM_TEXEL(p, page), r * k);
    imageStore(u_sh_g_out, LM_TEXEL(p, page), g * k);
    imageStore(u_sh_b_out, LM_TEXEL(p, page), b * k);
}
