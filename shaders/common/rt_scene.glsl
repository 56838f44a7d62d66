// The scene as ray-tracing hit shaders see it; mirrors himalaya/scene/gpu/accel.py
// (GEOMETRY_INFO) and the merged VERTEX buffer of himalaya/scene/gpu/layout.py.
//
// One GeometryInfo record per (TLAS instance, BLAS geometry). A TLAS instance's
// instanceCustomIndex is the index of its first record and its geometries follow in
// BLAS order, so a hit shader's record is
//     geometry_infos[gl_InstanceCustomIndexEXT + gl_GeometryIndexEXT]
// (RT_GEOMETRY_INDEX below). Vertices and indices are fetched through the record's
// device addresses, like a draw record: index i of the primitive's triangle t is
// indices[first_index + 3 t + i], its vertex is vertices[index + vertex_offset].
//
// Include before any code (it enables extensions). Define RT_GEOMETRY_SET and
// RT_GEOMETRY_BINDING first to declare the records as a storage buffer there; otherwise
// reach them with RtGeometryInfos(address).
#ifndef HIMALAYA_RT_SCENE_GLSL
#define HIMALAYA_RT_SCENE_GLSL

#extension GL_EXT_buffer_reference : require
#extension GL_EXT_scalar_block_layout : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require

struct GeometryInfo {
    uint64_t vertex_address;  // the merged vertex buffer (72-byte VERTEX records)
    uint64_t index_address;   // the merged uint32 index buffer
    uint first_index;         // the primitive's first index
    int vertex_offset;        // added to every index
    uint material;            // index into the material buffer
    uint instance;            // index into the instance buffer
};

// VERTEX of layout.py: tightly packed, hence scalar layout.
struct RtVertex {
    vec3 position;
    vec3 normal;
    vec4 tangent;
    vec2 uv0;
    vec2 uv1;
    vec4 color;
};

layout(buffer_reference, scalar, buffer_reference_align = 4) readonly buffer RtVertices {
    RtVertex vertices[];
};
layout(buffer_reference, scalar, buffer_reference_align = 4) readonly buffer RtIndices {
    uint indices[];
};
layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer RtGeometryInfos {
    GeometryInfo records[];
};

#if defined(RT_GEOMETRY_SET) && defined(RT_GEOMETRY_BINDING)
layout(set = RT_GEOMETRY_SET, binding = RT_GEOMETRY_BINDING, std430)
readonly buffer GeometryInfoBuffer { GeometryInfo geometry_infos[]; };
#endif

// Only meaningful in hit shaders, where both built-ins exist.
#define RT_GEOMETRY_INDEX (uint(gl_InstanceCustomIndexEXT) + uint(gl_GeometryIndexEXT))

// The triangle's three vertex indices, vertex_offset applied.
uvec3 rt_triangle(GeometryInfo g, uint primitive) {
    RtIndices ib = RtIndices(g.index_address);
    uint base = g.first_index + 3u * primitive;
    return uvec3(ib.indices[base], ib.indices[base + 1u], ib.indices[base + 2u])
        + uvec3(uint(g.vertex_offset));
}

RtVertex rt_vertex(GeometryInfo g, uint index) {
    return RtVertices(g.vertex_address).vertices[index];
}

// hitAttributeEXT barycentrics (weights of vertices 1 and 2) -> weights of all three.
vec3 rt_barycentrics(vec2 attribs) {
    return vec3(1.0 - attribs.x - attribs.y, attribs.x, attribs.y);
}

#endif
