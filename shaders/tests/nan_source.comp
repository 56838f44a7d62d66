#version 460
// Test-only source for tests/viewer/test_image_view.py: four column bands of a finite
// ramp, NaN in red, +Inf in green, and negatives (top half) / -Inf alpha (bottom half).
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 2, binding = 0, rgba32f) uniform writeonly image2D u_out;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(u_out);
    if (any(greaterThanEqual(p, size))) return;
    float t = (float(p.y) + 0.5) / float(size.y);
    vec4 v = vec4(t, 0.5 * t, 0.25, 1.0);
    int band = p.x * 4 / size.x;
    float nan_ = uintBitsToFloat(0x7fc00000u);
    float inf = uintBitsToFloat(0x7f800000u);
    if (band == 1) v.r = nan_;
    if (band == 2) v.g = inf;
    if (band == 3) v = p.y < size.y / 2 ? vec4(-1.0, -2.0, -3.0, 1.0) : vec4(-1.0, 0.0, 0.0, -inf);
    imageStore(u_out, p, v);
}
