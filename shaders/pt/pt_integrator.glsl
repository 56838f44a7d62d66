// The path integrator both path tracers share (the reference view, pt.rgen, and the
// lightmap bake, bake/lightmap_integrate.rgen): BSDF sampling by estimated Fresnel
// weight (GGX VNDF or cosine), next-event estimation of the environment, emissive
// triangles and punctual lights with the power heuristic, Russian roulette.
// Include in a ray-generation shader after frame.glsl, scene.glsl, brdf.glsl,
// sampling.glsl, pt_common.glsl, pt_lights.glsl and pt_payload.glsl.
#ifndef HIMALAYA_PT_INTEGRATOR_GLSL
#define HIMALAYA_PT_INTEGRATOR_GLSL

layout(set = 0, binding = SET0_TLAS) uniform accelerationStructureEXT tlas;

layout(location = 0) rayPayloadEXT PathHit hit;
layout(location = 1) rayPayloadEXT uint visible;

const float T_MAX = 1e30;
// single-sided geometry exists from its front only, as the raster path culls it
// (himalaya/scene/gpu/accel.py: double-sided instances disable the culling)
const uint PT_RAY_FLAGS = gl_RayFlagsCullBackFacingTrianglesEXT;

bool unoccluded(vec3 origin, vec3 dir, float t_max) {
    visible = 0u;
    traceRayEXT(tlas, PT_RAY_FLAGS | gl_RayFlagsTerminateOnFirstHitEXT
                | gl_RayFlagsSkipClosestHitShaderEXT,
                0xFF, 0, 0, 1, origin, 0.0, dir, t_max, 1);
    return visible != 0u;
}

struct Lobe {
    vec3 f0;
    vec3 diffuse;
    float alpha;
    float p_spec;  // probability of sampling the specular lobe
};

Lobe lobe_of(PathHit h, vec3 V) {
    Lobe l;
    l.f0 = specular_f0(h.base_color, h.metallic);
    l.diffuse = diffuse_color(h.base_color, h.metallic);
    l.alpha = perceptual_to_alpha(h.roughness);
    float NoV = max(dot(h.normal, V), MIN_N_DOT_V);
    vec3 F = F_Schlick(l.f0, NoV);
    float ws = luminance(F);
    float wd = luminance(l.diffuse * (1.0 - F));
    l.p_spec = ws + wd > 0.0 ? clamp(ws / (ws + wd), 0.05, 0.95) : 0.5;
    if (wd <= 0.0) l.p_spec = 1.0;
    return l;
}

// The BSDF times cos(theta_l), and the pdf of sampling L the way bsdf_sample does.
vec3 bsdf_eval(PathHit h, Lobe l, vec3 V, vec3 L, out float pdf) {
    pdf = 0.0;
    vec3 N = h.normal;
    float NoL = dot(N, L);
    if (NoL <= 0.0 || dot(h.geometric, L) <= 0.0) return vec3(0.0);
    BrdfSample b = eval_brdf(N, V, L, h.base_color, h.metallic, h.roughness);
    vec3 t, bt;
    orthonormal_basis(N, t, bt);
    vec3 v_local = vec3(dot(V, t), dot(V, bt), dot(V, N));
    vec3 H = safe_normalize(V + L, N);
    vec3 h_local = vec3(dot(H, t), dot(H, bt), dot(H, N));
    float p_spec = pdf_ggx_vndf_reflected(v_local, h_local, l.alpha);
    pdf = l.p_spec * p_spec + (1.0 - l.p_spec) * NoL * INV_PI;
    return (b.diffuse + b.specular) * NoL;
}

vec3 bsdf_sample(PathHit h, Lobe l, vec3 V, vec3 u, out vec3 L, out float pdf) {
    vec3 N = h.normal;
    vec3 t, bt;
    orthonormal_basis(N, t, bt);
    if (u.x < l.p_spec) {
        vec3 v_local = vec3(dot(V, t), dot(V, bt), max(dot(V, N), MIN_N_DOT_V));
        vec3 h_local = sample_ggx_vndf(normalize(v_local), u.yz, l.alpha);
        vec3 H = t * h_local.x + bt * h_local.y + N * h_local.z;
        L = reflect(-V, H);
    } else {
        vec3 c = sample_cosine_hemisphere(u.yz);
        L = t * c.x + bt * c.y + N * c.z;
    }
    return bsdf_eval(h, l, V, L, pdf);
}

// One path from origin along dir, as both integrators trace it: ``prev_pdf`` is the pdf
// of the sample that chose dir (0: a camera ray, nothing to weigh emission against);
// the path's vertices count from ``first_bounce`` (1 when the path starts at a surface
// the caller shades itself) up to ``max_bounces``; ``first`` is its first hit (t < 0:
// the ray missed). Returns the radiance arriving at origin from dir.
vec3 trace_path(vec3 origin, vec3 dir, float prev_pdf, uint first_bounce, uint max_bounces,
                uint rr_start, uint pixel_seed, uint n, inout uint dim, out PathHit first) {
    vec3 L = vec3(0.0);
    vec3 throughput = vec3(1.0);
    first.t = -1.0;
    for (uint bounce = first_bounce; bounce <= max_bounces; ++bounce) {
        hit.t = -1.0;
        traceRayEXT(tlas, PT_RAY_FLAGS, 0xFF, 0, 0, 0, origin, 0.0, dir, T_MAX, 0);
        if (hit.t < 0.0) {
            vec3 Le = env_radiance(dir);
            float w = prev_pdf > 0.0 ? power_heuristic(prev_pdf, env_pdf(dir)) : 1.0;
            L += throughput * Le * w;
            break;
        }
        if (bounce == first_bounce) first = hit;
        if (any(greaterThan(hit.emissive, vec3(0.0))) && (hit.flags & 1u) != 0u) {
            float w = 1.0;
            if (prev_pdf > 0.0 && hit.emitter_density > 0.0) {
                float cos_l = max(dot(hit.geometric, -dir), 1e-8);
                float light_pdf = hit.emitter_density * hit.t * hit.t / cos_l;
                w = power_heuristic(prev_pdf, light_pdf);
            }
            L += throughput * hit.emissive * w;
        }
        if (bounce == max_bounces) break;

        vec3 V = -dir;
        Lobe lobe = lobe_of(hit, V);
        vec3 P = offset_ray(hit.position, hit.geometric);
        // next-event estimation: the environment
        {
            float pdf_env;
            vec3 Ld = sample_env(ld_sample(pixel_seed, n, dim++), pdf_env);
            if (pdf_env > 0.0) {
                float pdf_bsdf;
                vec3 f = bsdf_eval(hit, lobe, V, Ld, pdf_bsdf);
                if (any(greaterThan(f, vec3(0.0))) && unoccluded(P, Ld, T_MAX)) {
                    L += throughput * f * env_radiance(Ld) / pdf_env
                         * power_heuristic(pdf_env, pdf_bsdf);
                }
            }
        }
        // next-event estimation: an emissive triangle, chosen by power
        {
            vec2 u2 = ld_sample(pixel_seed, n, dim++);
            vec2 u3 = ld_sample(pixel_seed, n, dim++);
            vec3 lp, ln, Le;
            float area_pdf;
            if (sample_emitter(vec3(u2, u3.x), lp, ln, Le, area_pdf)) {
                vec3 to = lp - P;
                float d2 = dot(to, to);
                float d = sqrt(d2);
                vec3 Ld = to / d;
                float cos_l = dot(ln, -Ld);
                if (cos_l > 0.0 && d > 0.0) {
                    float light_pdf = area_pdf * d2 / cos_l;
                    float pdf_bsdf;
                    vec3 f = bsdf_eval(hit, lobe, V, Ld, pdf_bsdf);
                    if (any(greaterThan(f, vec3(0.0))) && unoccluded(P, Ld, d * (1.0 - 1e-4))) {
                        L += throughput * f * Le / light_pdf
                             * power_heuristic(light_pdf, pdf_bsdf);
                    }
                }
            }
        }
        // next-event estimation: one punctual light, chosen uniformly (delta: no MIS)
        if (g_frame.light_count > 0u) {
            vec2 u = ld_sample(pixel_seed, n, dim++);
            uint i = min(uint(u.x * float(g_frame.light_count)), g_frame.light_count - 1u);
            vec3 Ld;
            float t_max;
            // chosen with probability 1 / light_count
            vec3 E = light_irradiance(lights[i], P, Ld, t_max) * float(g_frame.light_count);
            float pdf_unused;
            vec3 f = bsdf_eval(hit, lobe, V, Ld, pdf_unused);
            if (any(greaterThan(f * E, vec3(0.0))) && unoccluded(P, Ld, t_max)) {
                L += throughput * f * E;
            }
        }
        // continue the path by sampling the BSDF
        vec2 ua = ld_sample(pixel_seed, n, dim++);
        vec2 ub = ld_sample(pixel_seed, n, dim++);
        vec3 next;
        float pdf;
        vec3 f = bsdf_sample(hit, lobe, V, vec3(ua, ub.x), next, pdf);
        if (!(pdf > 0.0) || all(equal(f, vec3(0.0)))) break;
        throughput *= f / pdf;
        if (bounce + 1u >= rr_start) {
            float q = min(max(throughput.r, max(throughput.g, throughput.b)), 0.95);
            if (ub.y >= q) break;
            throughput /= q;
        }
        prev_pdf = pdf;
        origin = P;
        dir = next;
    }

    return L;
}

#endif
