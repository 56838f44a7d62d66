// The bake's light in the raster path (pass forward_baked): in place of the sky's
// image-based light, the lightmap's irradiance for the diffuse lobe, turned to the
// normal-mapped normal by the texel's L1 harmonics (without lightmap texels, an object
// marked dynamic, the probes' band-2 irradiance), and for the specular lobe the
// reflection probes, box-projected and blended by how deep the point is inside each
// probe's box, with the sky's prefiltered map behind them darkened where the lightmap
// says the sky is hidden (specular occlusion). Slots from binding 3 on (after the lit
// slots of forward.frag); push constants as BakedPush. Defines: LM_ARRAY (the pages are
// a 2D array), PROBES (the probes slot is wired), PROBE_ARRAY (more than one probe).
#ifndef HIMALAYA_BAKED_LIGHT_GLSL
#define HIMALAYA_BAKED_LIGHT_GLSL

#include "color.glsl"
#include "draw_lightmaps.glsl"
#include "lighting.glsl"
#include "probes.glsl"
#include "params/forward_baked.glsl"

#ifdef LM_ARRAY
layout(set = 2, binding = 3) uniform sampler2DArray u_lm_irradiance;
layout(set = 2, binding = 4) uniform sampler2DArray u_lm_sh_r;
layout(set = 2, binding = 5) uniform sampler2DArray u_lm_sh_g;
layout(set = 2, binding = 6) uniform sampler2DArray u_lm_sh_b;
#define LM_COORD(uv, page) vec3(uv, float(page))
#else
layout(set = 2, binding = 3) uniform sampler2D u_lm_irradiance;
layout(set = 2, binding = 4) uniform sampler2D u_lm_sh_r;
layout(set = 2, binding = 5) uniform sampler2D u_lm_sh_g;
layout(set = 2, binding = 6) uniform sampler2D u_lm_sh_b;
#define LM_COORD(uv, page) (uv)
#endif

#ifdef PROBES
#ifdef PROBE_ARRAY
layout(set = 2, binding = 7) uniform samplerCubeArray u_probes;
#define PROBE_SAMPLE(dir, i, lod) textureLod(u_probes, vec4(dir, float(i)), lod)
#else
layout(set = 2, binding = 7) uniform samplerCube u_probes;
#define PROBE_SAMPLE(dir, i, lod) textureLod(u_probes, dir, lod)
#endif
#endif

layout(push_constant) uniform BakedPush {
    DrawLightmaps draw_lightmaps;  // a row per draw
    ReflectionProbes probes;       // the bake's kept probes, in the cube array's order
    uint probe_count;
    float probe_lod;               // the probes' mip of perceptual roughness 1
} pc_baked;

const float BL_SH_Y0 = 0.28209479177;  // 1 / (2 sqrt(pi))
const float BL_SH_Y1 = 0.48860251190;  // sqrt(3) / (2 sqrt(pi))

// Irradiance at unit normal n of the radiance whose L1 harmonics are c (xyz: l = 1 in
// x, y, z order; w: l = 0): the bands' cosine-lobe factors pi and 2 pi / 3.
float sh_irradiance(vec4 c, vec3 n) {
    return PI * BL_SH_Y0 * c.w + (2.0 * PI / 3.0) * BL_SH_Y1 * dot(c.xyz, n);
}

// The lightmap's irradiance for a shading normal: the baked irradiance (at the vertex
// normal, denoised) times how the harmonics change from the vertex normal to the
// shading one. Equal normals give the baked value exactly; the floor, a twentieth of the
// harmonics' mean, keeps a texel whose harmonics nearly vanish at its normal (noise)
// from amplifying them.
vec3 lightmap_irradiance(DrawLightmap row, vec2 uv1, vec3 vertex_normal, vec3 N) {
    vec2 uv = uv1 * row.scale_offset.xy + row.scale_offset.zw;
    vec3 E = max(texture(u_lm_irradiance, LM_COORD(uv, row.page)).rgb, vec3(0.0));
    vec4 r = texture(u_lm_sh_r, LM_COORD(uv, row.page));
    vec4 g = texture(u_lm_sh_g, LM_COORD(uv, row.page));
    vec4 b = texture(u_lm_sh_b, LM_COORD(uv, row.page));
    vec3 n = safe_normalize(vertex_normal, N);
    vec3 at_vertex = max(vec3(sh_irradiance(r, n), sh_irradiance(g, n), sh_irradiance(b, n)),
                         vec3(0.0));
    vec3 at_shading = max(vec3(sh_irradiance(r, N), sh_irradiance(g, N), sh_irradiance(b, N)),
                          vec3(0.0));
    vec3 floor_ = 0.05 * max(PI * BL_SH_Y0 * vec3(r.w, g.w, b.w), vec3(0.0)) + 1e-12;
    vec3 ratio = clamp((at_shading + floor_) / (at_vertex + floor_), 0.0, 4.0);
    return sanitize(E * ratio);
}

// Specular occlusion from a visibility (Lagarde and de Rousiers 2014, "Moving Frostbite
// to PBR", eq. 30): a rough or head-on lobe is occluded about as much as the diffuse
// one, a smooth grazing one less. alpha: GGX roughness.
float specular_occlusion(float NoV, float visibility, float alpha) {
    return saturate(pow(NoV + visibility, exp2(-16.0 * alpha - 1.0)) - 1.0 + visibility);
}

// The probes' reflected radiance along R at P (rgb) and how much of the reflection is
// theirs (a, at most 1; the rest is the sky's). A probe covers fully inside its parallax
// box (a room's surfaces lie on its faces) and fades out over probe_blend metres beyond
// it, so that neighbouring boxes blend across their shared faces. Of the probes covering
// P, the two nearest it (the least parallax error; among boxes of different depth around
// P, the one P lies deeper in) are blended. A reflected ray is projected onto the box's
// closed faces; one leaving through an open face (the probe's rays escaped there), or
// leaving the box at once (from a surface on or beyond a face, pointing away: the far
// side of an object the probe looks at), takes the sky's reflection instead (a convex
// object in the open does not see itself in a probe beside it).
#ifdef PROBES
const uint NO_PROBE = 0xFFFFFFFFu;

// The two covering probes nearest P (NO_PROBE where fewer cover it), their weights, and
// how fully the probes cover P (1 inside a box, fading to 0 over probe_blend beyond).
float select_probes(vec3 P, out uint best[2], out float weight[2]) {
    best[0] = best[1] = NO_PROBE;
    weight[0] = weight[1] = 0.0;
    float coverage = 0.0;
    float blend = max(u_params.probe_blend, 1e-4);
    for (uint i = 0u; i < pc_baked.probe_count; ++i) {
        // the fields it needs, not the whole record (its harmonics are 144 bytes)
        vec3 lo = pc_baked.probes.probes[i].box_min.xyz;
        vec3 hi = pc_baked.probes.probes[i].box_max.xyz;
        if (any(greaterThan(lo, hi))) continue;  // no box (never measured)
        float outside = length(max(max(lo - P, P - hi), vec3(0.0)));
        float c = saturate(1.0 - outside / blend);
        if (c <= 0.0) continue;
        coverage = max(coverage, c);
        vec3 inside = min(P - lo, hi - P);
        vec3 to_probe = P - pc_baked.probes.probes[i].position.xyz;
        float w = c * (blend + max(min(inside.x, min(inside.y, inside.z)), 0.0))
                / (0.01 + dot(to_probe, to_probe));
        if (w > weight[0]) {
            best[1] = best[0];
            weight[1] = weight[0];
            best[0] = i;
            weight[0] = w;
        } else if (w > weight[1]) {
            best[1] = i;
            weight[1] = w;
        }
    }
    return coverage;
}

// The irradiance of the band-2 harmonics c at unit normal n (ringing can take it below 0).
vec3 sh9_irradiance(vec4 c[9], vec3 n) {
    vec3 e = c[0].rgb * 0.28209479177
           + (c[1].rgb * n.y + c[2].rgb * n.z + c[3].rgb * n.x) * 0.48860251190
           + (c[4].rgb * (n.x * n.y) + c[5].rgb * (n.y * n.z) + c[7].rgb * (n.x * n.z))
             * 1.09254843059
           + c[6].rgb * (0.31539156525 * (3.0 * n.z * n.z - 1.0))
           + c[8].rgb * (0.54627421530 * (n.x * n.x - n.y * n.y));
    return max(e, vec3(0.0));
}
#endif

// The probes' irradiance at P for normal N (rgb) and their coverage (a): what lights a
// surface with no lightmap texels (an object marked dynamic).
vec4 probe_irradiance(vec3 P, vec3 N) {
    vec3 sum = vec3(0.0);
    float coverage = 0.0;
#ifdef PROBES
    uint best[2];
    float weight[2];
    coverage = select_probes(P, best, weight);
    float total = 0.0;
    for (int k = 0; k < 2; ++k) {
        if (best[k] == NO_PROBE) break;
        sum += weight[k] * sanitize(sh9_irradiance(pc_baked.probes.probes[best[k]].irradiance,
                                                   N));
        total += weight[k];
    }
    if (total > 0.0) sum /= total;
#endif
    return vec4(sum, coverage);
}

vec4 probe_reflection(vec3 P, vec3 R, float lod) {
    vec3 sum = vec3(0.0);
    float coverage = 0.0;
#ifdef PROBES
    // the two probes that weigh most (a third adds little and costs a cube lookup per
    // sample: where every box covers an open scene, all of them would be read)
    uint best[2];
    float weight[2];
    coverage = select_probes(P, best, weight);
    // a direction with no zero component: the box's slabs then give finite distances
    vec3 Rs = mix(R, sign(R) * 1e-6, lessThan(abs(R), vec3(1e-6)));
    Rs = mix(Rs, vec3(1e-6), equal(Rs, vec3(0.0)));
    float closed = 0.0;  // the weight of the probes whose faces the ray leaves through
    for (int k = 0; k < 2; ++k) {
        if (best[k] == NO_PROBE) break;
        vec3 lo = pc_baked.probes.probes[best[k]].box_min.xyz;
        vec3 hi = pc_baked.probes.probes[best[k]].box_max.xyz;
        vec4 position = pc_baked.probes.probes[best[k]].position;
        // the distance to where the ray leaves the box, through a closed face
        vec3 t_far = max((hi - P) / Rs, (lo - P) / Rs);
        uint open = uint(position.w);
        for (int a = 0; a < 3; ++a) {
            uint face = uint(2 * a) + (Rs[a] > 0.0 ? 0u : 1u);
            if (((open >> face) & 1u) != 0u) t_far[a] = 1e30;
        }
        float t = min(t_far.x, min(t_far.y, t_far.z));
        if (t >= 1e29) continue;  // out through an open face: the sky's
        // out at once (P on or beyond a face, the ray pointing away: the back of an
        // object the probe looks at): the probe saw nothing of what the ray meets
        if (t <= 1e-4) continue;
        // from beyond the box (its fade), the cube is read along the ray: a projection
        // from outside has no meaning
        bool inside = all(greaterThanEqual(P, lo - 1e-4)) && all(lessThanEqual(P, hi + 1e-4));
        vec3 projected = inside ? safe_normalize(P + t * R - position.xyz, R) : R;
        vec3 dir = safe_normalize(mix(R, projected, u_params.parallax), R);
        sum += weight[k] * sanitize(PROBE_SAMPLE(dir, best[k], lod).rgb);
        closed += weight[k];
    }
    float total = weight[0] + weight[1];
    if (closed > 0.0) sum /= closed;
    coverage *= total > 0.0 ? closed / total : 0.0;
#endif
    return vec4(sum, coverage);
}

// Image-based light from the bake: what image_based_light gives from the sky alone.
// vertex_normal: the interpolated normal the bake's texels saw (no normal map);
// draw: the Draw record, whose row says where its lightmap texels lie.
// ao: the screen-space occlusion (no_ambient_occlusion without it); on lightmapped
// surfaces it applies by the knob lightmap_ao, since the bake holds the occlusion its
// texels resolve: objects without lightmap texels (dynamic ones) take it fully.
vec3 baked_light(Surface s, vec3 P, vec3 V, vec2 dfg, vec3 compensation, uint draw,
                 vec2 uv1, vec3 vertex_normal, AmbientOcclusion ao) {
    vec3 N = s.normal;
    vec3 R = reflect(-V, N);
    vec3 f0 = specular_f0(s.base_color, s.metallic);
    vec3 E_spec = f0 * dfg.x + dfg.y;
    bool sky = g_frame.prefiltered_cubemap != 0u;
    // the sky's irradiance at N, unoccluded (the irradiance map holds E / pi)
    vec3 open = sky ? PI * g_frame.env_intensity *
        texture(bindless_cubemaps[nonuniformEXT(g_frame.irradiance_cubemap)], N).rgb
        : vec3(0.0);
    DrawLightmap row = pc_baked.draw_lightmaps.rows[draw];
    vec3 E;
    float sky_occlusion = 1.0;
    if (row.lightmapped == 0u) {
        // no lightmap texels (an object marked dynamic): the probes' irradiance, the
        // sky's where they do not reach
        vec4 probed = probe_irradiance(P, N);
        E = probed.rgb * probed.a + (1.0 - probed.a) * open;
    } else {
        E = lightmap_irradiance(row, uv1, vertex_normal, N);
        float unoccluded = luminance(open);
        float visibility = unoccluded > 0.0 ? saturate(luminance(E) / unoccluded) : 1.0;
        float NoV = saturate(dot(N, V));
        sky_occlusion = mix(1.0, specular_occlusion(NoV, visibility,
                                                    perceptual_to_alpha(s.roughness)),
                            u_params.specular_occlusion);
    }
    vec4 local = probe_reflection(P, R, s.roughness * pc_baked.probe_lod);
    vec3 sky_specular = sky ? g_frame.env_intensity * textureLod(
        bindless_cubemaps[nonuniformEXT(g_frame.prefiltered_cubemap)], R,
        s.roughness * g_frame.prefiltered_mips).rgb : vec3(0.0);
    vec3 reflected = local.rgb * local.a + (1.0 - local.a) * sky_occlusion * sky_specular;
    vec3 specular_visibility = ambient_specular_visibility(s, N, R, f0, ao);
    vec3 diffuse_visibility = ambient_diffuse_visibility(s, ao);
    if (row.lightmapped != 0u) {
        // the bake holds this surface's occlusion (the lightmap's and, in the probes'
        // captures and the sky's specular occlusion, the reflection's)
        specular_visibility = mix(vec3(s.occlusion), specular_visibility, u_params.lightmap_ao);
        diffuse_visibility = mix(vec3(s.occlusion), diffuse_visibility, u_params.lightmap_ao);
    }
    vec3 specular = reflected * E_spec * compensation * specular_visibility;
    vec3 diffuse = E * INV_PI * diffuse_color(s.base_color, s.metallic)
                 * diffuse_fresnel_weight(f0, saturate(dot(N, V))) * diffuse_visibility;
    return diffuse + specular;
}

#endif
