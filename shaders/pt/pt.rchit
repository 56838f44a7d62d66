#version 460
// The surface a path ray hit: interpolated vertex data, the material evaluated.
#extension GL_EXT_ray_tracing : require
#extension GL_EXT_nonuniform_qualifier : require
#define RT_GEOMETRY_SET 0
#include "set0.glsl"
#define RT_GEOMETRY_BINDING SET0_GEOMETRY_INFO
#include "rt_scene.glsl"
#define MATERIAL_LOD0
#include "material.glsl"
#include "pt_payload.glsl"
#include "pt_lights.glsl"

layout(location = 0) rayPayloadInEXT PathHit hit;
hitAttributeEXT vec2 attribs;

void main() {
    GeometryInfo g = geometry_infos[RT_GEOMETRY_INDEX];
    uvec3 tri = rt_triangle(g, uint(gl_PrimitiveID));
    vec3 w = rt_barycentrics(attribs);
    RtVertex a = rt_vertex(g, tri.x), b = rt_vertex(g, tri.y), c = rt_vertex(g, tri.z);
    Instance inst = instances[g.instance];
    vec3 p = w.x * a.position + w.y * b.position + w.z * c.position;
    vec3 n = w.x * a.normal + w.y * b.normal + w.z * c.normal;
    vec4 t4 = w.x * a.tangent + w.y * b.tangent + w.z * c.tangent;
    vec2 uv0 = w.x * a.uv0 + w.y * b.uv0 + w.z * c.uv0;
    vec2 uv1 = w.x * a.uv1 + w.y * b.uv1 + w.z * c.uv1;
    vec4 color = w.x * a.color + w.y * b.color + w.z * c.color;
    vec3 world = (gl_ObjectToWorldEXT * vec4(p, 1.0)).xyz;
    vec3 geo = cross(b.position - a.position, c.position - a.position);
    geo = safe_normalize(mat3(inst.normal_matrix) * geo, safe_normalize(n));
    vec3 shading = safe_normalize(mat3(inst.normal_matrix) * n, geo);
    vec4 tangent = vec4(mat3(inst.model) * t4.xyz, t4.w < 0.0 ? -1.0 : 1.0);
    // the side the ray came from decides front or back; the material turns a double-sided
    // surface's frame over for its back, as the raster path's does
    bool front = dot(geo, gl_WorldRayDirectionEXT) < 0.0;
    if (dot(shading, geo) < 0.0) shading = -shading;
    Surface s = evaluate_material(g.material, shading, tangent, uv0, uv1, color, front);
    if (!front) geo = -geo;
    hit.position = world;
    hit.t = gl_HitTEXT;
    hit.normal = dot(s.normal, geo) < 0.0 ? reflect(s.normal, geo) : s.normal;
    hit.geometric = geo;
    hit.base_color = s.base_color;
    hit.alpha = s.alpha;
    hit.metallic = s.metallic;
    hit.roughness = s.roughness;
    hit.emissive = s.emissive;
    hit.flags = front ? 1u : 0u;
    hit.record = RT_GEOMETRY_INDEX;
    hit.primitive = uint(gl_PrimitiveID);
    // textured emission is not in the emitter table (himalaya/scene/light_sampling.py)
    Material m = materials[g.material];
    bool tabled = m.tex[SLOT_EMISSIVE] == 0u && any(greaterThan(m.emissive.rgb, vec3(0.0)));
    hit.emitter_density = tabled ? emitter_area_pdf(m.emissive.rgb) : 0.0;
}
