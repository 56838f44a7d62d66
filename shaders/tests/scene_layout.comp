#version 460
// Copies every field of Material[0], Instance[0], Draw[0] and Light[0], in declaration
// order, into a float buffer so a test can check the host dtypes' offsets.
#extension GL_EXT_nonuniform_qualifier : require
#include "scene.glsl"

layout(local_size_x = 1) in;
layout(set = 2, binding = 0, std430) writeonly buffer Out { float v[]; } o;

void main() {
    int k = 0;
    Material m = materials[0];
    for (int i = 0; i < 4; ++i) o.v[k++] = m.base_color[i];
    for (int i = 0; i < 4; ++i) o.v[k++] = m.emissive[i];
    o.v[k++] = m.metallic;
    o.v[k++] = m.roughness;
    o.v[k++] = m.normal_scale;
    o.v[k++] = m.occlusion_strength;
    o.v[k++] = m.alpha_cutoff;
    o.v[k++] = float(m.alpha_mode);
    o.v[k++] = float(m.double_sided);
    o.v[k++] = float(m.texcoords);
    for (int i = 0; i < 8; ++i) o.v[k++] = float(m.tex[i]);
    for (int i = 0; i < 10; ++i) for (int j = 0; j < 4; ++j) o.v[k++] = m.uv_transform[i][j];
    Instance inst = instances[0];
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = inst.model[c][r];
    for (int c = 0; c < 4; ++c) for (int r = 0; r < 4; ++r) o.v[k++] = inst.normal_matrix[c][r];
    Draw d = draws[0];
    o.v[k++] = float(d.index_count);
    o.v[k++] = float(d.first_index);
    o.v[k++] = float(d.vertex_offset);
    o.v[k++] = float(d.instance);
    o.v[k++] = float(d.material);
    o.v[k++] = float(d.bucket);
    o.v[k++] = float(d.pad0);
    o.v[k++] = float(d.pad1);
    for (int i = 0; i < 4; ++i) o.v[k++] = d.sphere[i];
    Light l = lights[0];
    for (int i = 0; i < 4; ++i) o.v[k++] = l.position_range[i];
    for (int i = 0; i < 4; ++i) o.v[k++] = l.direction_type[i];
    for (int i = 0; i < 4; ++i) o.v[k++] = l.color_intensity[i];
    for (int i = 0; i < 4; ++i) o.v[k++] = l.cone[i];
}
