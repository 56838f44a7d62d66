// Cube-face and equirect conventions of the IBL baker; mirrored by
// himalaya/scene/ibl/cubemap.py and himalaya/scene/environment.py.
#ifndef HIMALAYA_IBL_CUBE_GLSL
#define HIMALAYA_IBL_CUBE_GLSL

#include "brdf.glsl"

// The world direction that a samplerCube lookup maps to face `face` (Vulkan layer order
// +X, -X, +Y, -Y, +Z, -Z) at face coordinates st in [0, 1]^2 (s along a row, t down the
// rows): the inverse of the major-axis table of the Vulkan spec ("Cube Map Face
// Selection"), so texture(cube, d) returns what the bake stored for d. Not normalized.
vec3 cube_direction(uint face, vec2 st) {
    vec2 c = 2.0 * st - 1.0;
    switch (face) {
        case 0u: return vec3(1.0, -c.y, -c.x);
        case 1u: return vec3(-1.0, -c.y, c.x);
        case 2u: return vec3(c.x, 1.0, c.y);
        case 3u: return vec3(c.x, -1.0, -c.y);
        case 4u: return vec3(c.x, -c.y, 1.0);
        default: return vec3(-c.x, -c.y, -1.0);
    }
}

// Unit direction through the centre of texel p of a size x size face.
vec3 cube_texel_direction(uint face, uvec2 p, uint size) {
    return normalize(cube_direction(face, (vec2(p) + 0.5) / float(size)));
}

// The solid angle that the face rectangle from its centre to the point (x, y) subtends
// (signed; the integral of dA / r^3): a texel's solid angle is the alternating sum of
// this at its four corners.
float cube_area_element(float x, float y) {
    return atan(x * y, sqrt(x * x + y * y + 1.0));
}

float cube_texel_solid_angle(uvec2 p, uint size) {
    float inv = 2.0 / float(size);
    float x0 = float(p.x) * inv - 1.0;
    float y0 = float(p.y) * inv - 1.0;
    float x1 = x0 + inv;
    float y1 = y0 + inv;
    return cube_area_element(x0, y0) - cube_area_element(x0, y1)
         - cube_area_element(x1, y0) + cube_area_element(x1, y1);
}

// Equirect coordinates of direction d: u = 0.5 + atan(x, -z) / 2pi, v = acos(y) / pi
// (v = 0 is +Y, the image centre is -Z, u = 0.75 is +X).
vec2 direction_to_equirect(vec3 d) {
    d = safe_normalize(d, vec3(0.0, 1.0, 0.0));
    // atan(0, 0) is undefined in GLSL: the poles get u = 0.5
    float phi = (abs(d.x) + abs(d.z) > 0.0) ? atan(d.x, -d.z) : 0.0;
    return vec2(0.5 + phi * (0.5 * INV_PI), acos(clamp(d.y, -1.0, 1.0)) * INV_PI);
}

#endif
