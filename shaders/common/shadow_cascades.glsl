// The sun's shadow cascades as the csm_shadow pass fits them to the camera every frame and
// writes them on the host (its host_uniform slot 'cascades'); every pass that reads the
// shadow map or draws into it reads this block. Mirrors SHADOW_CASCADES in
// himalaya/passes/raster/cascades_block.py (a test checks every offset).
// The includer defines CASCADES_BINDING, the set-2 binding of its 'cascades' slot.
#ifndef HIMALAYA_SHADOW_CASCADES_GLSL
#define HIMALAYA_SHADOW_CASCADES_GLSL

#define MAX_CASCADES 4

layout(set = 2, binding = CASCADES_BINDING, std140) uniform ShadowCascades {
    mat4 view_proj[MAX_CASCADES];  // world to each cascade's reverse-Z clip space
    vec4 splits;          // view-space far distance of each cascade
    uint count;           // cascades in use; 0: no shadows (no sun, or none fitted)
    int pcf_radius;       // texels: (2r+1)^2 bilinear compare taps
    float blend_band;     // fraction of a cascade blended into the next
    float fade_start;     // fraction of the shadow distance where shadows fade out
    float constant_bias;  // added to the reverse-Z reference depth at lookup
    float normal_offset;  // texels of the cascade, along the normal, at lookup
    float map_size;       // texels on a side of each cascade
} u_cascades;

#endif
