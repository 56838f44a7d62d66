#version 460
// RT tests: report what the hit was.
#extension GL_EXT_ray_tracing : require

struct Primary {
    float t;
    int primitive;
    int custom;
    int geometry;
    vec2 bary;
    uint front;
    uint any_hits;
    int instance;
};

layout(location = 0) rayPayloadInEXT Primary hit;
hitAttributeEXT vec2 attribs;

void main() {
    hit.t = gl_HitTEXT;
    hit.primitive = gl_PrimitiveID;
    hit.custom = gl_InstanceCustomIndexEXT;
    hit.geometry = gl_GeometryIndexEXT;
    hit.bary = attribs;
    hit.front = gl_HitKindEXT == gl_HitKindFrontFacingTriangleEXT ? 1u : 0u;
    hit.instance = gl_InstanceID;
}
