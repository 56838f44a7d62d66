// Per-pixel noise of the screen-space effects: interleaved gradient noise (Jimenez 2014),
// shifted every frame along an R2 sequence so that a temporal filter integrates it.
#ifndef HIMALAYA_SCREEN_NOISE_GLSL
#define HIMALAYA_SCREEN_NOISE_GLSL

float interleaved_gradient_noise(vec2 p) {
    return fract(52.9829189 * fract(dot(p, vec2(0.06711056, 0.00583715))));
}

// two numbers in [0, 1) for pixel p and frame f (0: the same every frame)
vec2 screen_noise(ivec2 p, uint f) {
    vec2 base = vec2(interleaved_gradient_noise(vec2(p)),
                     interleaved_gradient_noise(vec2(p.y, p.x) + vec2(47.0, 17.0)));
    return fract(base + float(f % 4096u) * vec2(0.7548776662, 0.5698402910));
}

#endif
