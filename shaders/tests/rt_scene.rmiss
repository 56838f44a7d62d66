#version 460
// RT scene test: nothing hit.
#extension GL_EXT_ray_tracing : require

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

void main() {
    hit.t = -1.0;
}
