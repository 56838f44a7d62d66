// Set 0's binding numbers. Generated from himalaya/rhi/frame_bindings.py (SET0);
// tests/gpu/test_frame_bindings.py checks that the two agree.
#ifndef HIMALAYA_SET0_GLSL
#define HIMALAYA_SET0_GLSL

#define SET0_FRAME 0
#define SET0_LIGHTS 1
#define SET0_MATERIALS 2
#define SET0_INSTANCES 3
#define SET0_DRAWS 4
#define SET0_GEOMETRY_INFO 5
#define SET0_TLAS 6
#define SET0_ENV_TABLE 7
#define SET0_EMITTERS 8

#endif
