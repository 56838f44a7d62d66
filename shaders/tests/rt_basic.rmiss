#version 460
// RT tests: primary miss; the any-hit count gathered on the way is kept.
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

void main() {
    hit.t = -1.0;
}
