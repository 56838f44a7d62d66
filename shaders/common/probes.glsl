// The scene's reflection probes (REFLECTION_PROBE of himalaya/scene/gpu/layout.py),
// reached by device address, and how a probe's cube texels are numbered: launch layer
// z = 6 probe + face (faces in Vulkan layer order +X, -X, +Y, -Y, +Z, -Z).
#ifndef HIMALAYA_PROBES_GLSL
#define HIMALAYA_PROBES_GLSL

#extension GL_EXT_buffer_reference : require

struct ReflectionProbe {
    vec4 position;  // xyz metres; w: bit i set where face i's rays escape (no parallax)
    vec4 box_min;   // xyz: the parallax box (zero until the bake measures it)
    vec4 box_max;
    vec4 irradiance[9];  // rgb: coefficient k of E(n) = sum_k c_k Y_k(n), bands 0-2
};

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer ReflectionProbes {
    ReflectionProbe probes[];
};

#endif
