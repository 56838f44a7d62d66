#version 460
// RT scene test: read the hit's geometry-info record (set 2, binding 4) and fetch its
// triangle through the record's vertex and index addresses.
#extension GL_EXT_ray_tracing : require
#define RT_GEOMETRY_SET 2
#define RT_GEOMETRY_BINDING 4
#include "rt_scene.glsl"

struct SceneHit {
    vec3 position;
    float t;
    uint material;
    uint instance;
    uint record;
    uint first_index;
    uint any_hits;
    int tlas_instance;
    int geometry;
    int primitive;
};

layout(location = 0) rayPayloadInEXT SceneHit hit;
hitAttributeEXT vec2 attribs;

void main() {
    uint record = RT_GEOMETRY_INDEX;
    GeometryInfo g = geometry_infos[record];
    uvec3 tri = rt_triangle(g, uint(gl_PrimitiveID));
    vec3 w = rt_barycentrics(attribs);
    vec3 p = w.x * rt_vertex(g, tri.x).position + w.y * rt_vertex(g, tri.y).position
        + w.z * rt_vertex(g, tri.z).position;
    hit.position = gl_ObjectToWorldEXT * vec4(p, 1.0);
    hit.t = gl_HitTEXT;
    hit.material = g.material;
    hit.instance = g.instance;
    hit.record = record;
    hit.first_index = g.first_index;
    hit.tlas_instance = gl_InstanceID;
    hit.geometry = gl_GeometryIndexEXT;
    hit.primitive = gl_PrimitiveID;
}
