// What a path-tracing ray brings back: the hit surface, evaluated (closest hit), or a
// miss (hit == 0). Shadow rays carry a single visibility flag at location 1.
#ifndef HIMALAYA_PT_PAYLOAD_GLSL
#define HIMALAYA_PT_PAYLOAD_GLSL

struct PathHit {
    vec3 position;
    float t;          // < 0: the ray missed
    vec3 normal;      // shading normal, on the side the ray came from
    float roughness;
    vec3 geometric;   // geometric normal, on the side the ray came from
    float metallic;
    vec3 base_color;
    float alpha;
    vec3 emissive;
    uint flags;       // bit 0: the ray hit the front face
    float emitter_density;  // NEE's density per unit area here; 0: not in the emitter table
    uint record;      // the hit's geometry-info record (rt_scene.glsl)
    uint primitive;   // the triangle within that record's primitive (gl_PrimitiveID)
    float pad0;
};

#endif
