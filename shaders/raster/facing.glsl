// Which side of a surface a fragment shows, as glTF means it: front faces wind
// counter-clockwise, or clockwise under a mirroring transform (negative determinant),
// which mesh.vert reports. gl_FrontFacing alone would call the front of a mirrored
// double-sided surface its back.
#ifndef HIMALAYA_FACING_GLSL
#define HIMALAYA_FACING_GLSL

layout(location = 8) flat in uint v_mirrored;

bool gltf_front_facing() {
    return gl_FrontFacing != (v_mirrored != 0u);
}

#endif
